"""numba's on-disk cache, invalidated by ANY kernel source change.

numba stamps a cached function with the source of its own file only: after an edit to
`kernel_plant.py`, `kernel_loop.run_one` (which inlines it) would load its stale machine code
from the cache. These locators (the in-tree, NUMBA_CACHE_DIR and user-wide ones, restricted to
this package) stamp every cached function here with one hash of all the kernel sources.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from numba.core import caching

_HERE = Path(__file__).resolve().parent


def _kernel_sources() -> list[Path]:
    return sorted([*_HERE.glob("kernel*.py"), _HERE / "discretize.py", _HERE / "params.py"])


def _stamp() -> str:
    h = hashlib.sha256()
    for f in _kernel_sources():
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


_STAMP = _stamp()


def _ours(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().parent == _HERE
    except OSError:
        return False


class _KernelStamp:
    def get_source_stamp(self) -> Any:
        return ("flexarm-kernel-sources", _STAMP)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class _UserProvided(_KernelStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_KernelStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_KernelStamp, caching.UserWideCacheLocator):
    pass


def install() -> None:
    """Put the locators first (idempotent); must run before the kernel's @njit(cache=True)."""
    classes = caching.CacheImpl._locator_classes
    if _UserProvided not in classes:
        classes[0:0] = [_UserProvided, _InTree, _UserWide]


install()
