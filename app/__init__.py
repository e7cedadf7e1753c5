"""flexarm web service: REST, websocket streaming, the 3D view and the CLI over flexarm_core."""
