"""Teaching-lab deployment: the image's own steps rehearsed, a class-sized load, hostile clients."""
