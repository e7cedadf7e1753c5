"""Helpers shared by the tests and the benchmarks (benchmarks import tests.support only):

- ``ports``: a free loopback port;
- ``waiting``: ``wait_until`` (a condition with a timeout, never a fixed sleep) and ``healthz``;
- ``servers``: the app in-process on uvicorn (``LiveServer``, ``live_server``), ``flexarm serve`` as a
  subprocess (``ServerProcess``, ``running_server``), a viewer-only app (``viewer_app``); every one
  waits for ``/healthz`` to say ``"ok"``;
- ``viser_client``: a headless viser client speaking its msgpack/zstd websocket protocol;
- ``browser``: Debian's chromium for playwright (``launch_chromium``, ``viser_frame``);
- ``classload``: a class of students as load (``run_load``), for benchmarks/load_class.py and
  tests/lab/test_load.py.
"""
