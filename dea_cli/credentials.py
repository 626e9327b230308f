"""Credentials kept out of every message and run file: one masking for every form a URL or a connection string
carries a secret in (``user:password@``, ``?password=``, ``&sslpassword=``, ``password=`` of a libpq string,
tokens and keys)."""

from __future__ import annotations

import re
from urllib.parse import unquote

__all__ = ["MASK", "mask_credentials", "mask_secrets_of", "secrets_in"]

MASK = "***"
_SECRET_NAMES = r"(?:ssl)?pass(?:word|wd)?|pwd|secret|(?:access_|auth_|api_?)?token|api_?key|private_key"
_USERINFO = re.compile(r"(?P<head>\b[A-Za-z][A-Za-z0-9+.-]*://[^:/?#@\s]*):(?P<secret>[^@\s]*?)@")
"""scheme://user:PASSWORD@ (the password up to the first @; an @ inside one must be written %40)."""
_PARAM = re.compile(rf"(?P<head>(?:^|(?<=[?&;\s]))(?:{_SECRET_NAMES})\s*=\s*)(?P<secret>[^&;#\s]*)", re.IGNORECASE)
"""password=SECRET as a query parameter (?.., &.., ;..) or a libpq keyword (host=h password=SECRET)."""


def mask_credentials(text: str) -> str:
    """``text`` with every credential in it masked (``postgresql://user:***@host/db``, ``?password=***``)."""
    text = _USERINFO.sub(lambda m: f"{m['head']}:{MASK}@", text)
    return _PARAM.sub(lambda m: f"{m['head']}{MASK}" if m["secret"] else m[0], text)


def secrets_in(text: str) -> list[str]:
    """The secrets ``text`` carries, as written and percent-decoded (to find them echoed elsewhere)."""
    found = [m["secret"] for rx in (_USERINFO, _PARAM) for m in rx.finditer(text) if m["secret"]]
    return sorted({v for s in found for v in (s, unquote(s))}, key=len, reverse=True)


def mask_secrets_of(text: str, source: str) -> str:
    """``text`` (e.g. a driver's error message) with every secret of ``source`` (the URL it was given) masked,
    wherever it appears, and its own credentials too."""
    for s in secrets_in(source):
        text = text.replace(s, MASK)
    return mask_credentials(text)
