"""The viser client page under a strict Content-Security-Policy.

viser ships its whole client as one ``index.html``: an inline loader script that instantiates a
small WebAssembly zstd decoder, unpacks a payload (``data-p``) and inserts one ``<style>`` and
one ``<script type="module">`` with the unpacked text. The policy allows exactly those inline
scripts by their SHA-256 (computed here by unpacking the payload as the loader does): no
'unsafe-inline' script, nothing from another origin. What else the client needs (see
``PagePolicy.header``) was found by running it in Chromium and listening for violations.
"""

from __future__ import annotations

import html as html_mod
import re
from dataclasses import dataclass

import zstandard

from ..security import csp, script_hash

__all__ = ["PagePolicy", "page_policy"]

_ALPHABET = "!#$%()*+,-./0123456789:;=?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_abcdefghijklmnopqrstuvwxyz{|}~"
_VALUE = {c: i for i, c in enumerate(_ALPHABET)}
_SCRIPT = re.compile(r"<script([^>]*)>(.*?)</script>", re.S)
_ATTR = re.compile(r'data-(p|ss|cs)="([^"]*)"')


@dataclass(frozen=True)
class PagePolicy:
    scripts: tuple[str, ...]  # CSP hash sources of the inline scripts (as inserted)
    styles: tuple[str, ...]  # ... and of the inline style elements

    def header(self, host: str) -> str:
        # What viser's client needs, found in Chromium (no violation left, checked by
        # tests/security/test_browser_security.py):
        # - Mantine (its UI kit) sets style attributes and inserts theme style elements at run
        #   time: styles need 'unsafe-inline' (styles cannot run code);
        # - it fetch()es embedded data: URLs (its WebAssembly Gaussian-splat sorter, the HDR
        #   environment map): connect-src data: reads bytes already in the page, sends nothing;
        # - the sorter is emscripten/embind, which builds its call wrappers with new Function at
        #   start-up: 'unsafe-eval' (and 'wasm-unsafe-eval' to compile it). That lets the page's
        #   own code evaluate strings; it does not let anything foreign in: no script runs unless
        #   its hash is listed (inline handlers like onerror=, injected <script>, other origins
        #   all stay blocked), and the page connects to this origin only.
        return csp(host, scripts=self.scripts, inline_styles=True, wasm=True, connect=("data:",),
                   eval_=True)


def _base88(s: str) -> bytes:
    """The loader's decoder: 5 characters -> 4 bytes (big-endian), a tail of r -> r - 1."""
    out = bytearray()
    n = len(s) - len(s) % 5
    for i in range(0, n, 5):
        v = 0
        for c in s[i : i + 5]:
            v = v * 88 + _VALUE[c]
        out += v.to_bytes(4, "big")
    r = len(s) % 5
    if r:
        v = 0
        for c in s[n:]:
            v = v * 88 + _VALUE[c]
        out += v.to_bytes(r - 1, "big")
    return bytes(out)


def page_policy(page: bytes) -> PagePolicy:
    """The hashes of every inline element ``page`` (viser's index.html) runs or inserts."""
    text = page.decode("utf-8")
    scripts: list[str] = []
    styles: list[str] = []
    for m in _SCRIPT.finditer(text):
        attrs, body = m.group(1), m.group(2)
        if "src=" in attrs:
            continue
        scripts.append(script_hash(body))
        data = {k: html_mod.unescape(v) for k, v in _ATTR.findall(attrs)}
        if "p" not in data:
            continue
        ss, cs = int(data.get("ss", "0")), int(data.get("cs", "0"))
        raw = zstandard.ZstdDecompressor().decompressobj().decompress(_base88(data["p"]))
        if len(raw) < ss + cs:
            raise ValueError("viser page: payload shorter than its declared parts")
        if ss:
            styles.append(script_hash(raw[:ss].decode("utf-8")))
        if cs:
            scripts.append(script_hash(raw[ss : ss + cs].decode("utf-8")))
    return PagePolicy(tuple(scripts), tuple(styles))
