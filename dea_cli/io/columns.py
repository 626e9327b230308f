"""Which column of a lab file is t, u and x, and in which unit.

The roles of a case: ``t``, ``u`` and ``x`` for one axis; ``t``, ``u_<axis>`` and ``x_<axis>`` for several (as
`dea export` names them). A role is found by ``--columns role=NAME|INDEX``, else by its name (``t``, ``u_kV``,
``Time (s)``, ``Voltage (kV)``, ``Laser displacement (mm)``) when one column alone answers. A unit comes from the
file (a TDMS ``unit_string``, a dSPACE ``Unit``), else the name (``(ms)``, ``[mm]``, ``_kV``), else the options.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from ..errors import DataError
from .labfiles import LabFile

__all__ = ["TIME_NAMES", "UNITS", "case_roles", "parse_columns", "resolve_columns", "split_unit", "unit_scale"]

UNITS: dict[str, dict[str, float]] = {
    "t": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "u": {"kV": 1.0, "V": 1e-3},
    "x": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
}
"""The units each quantity may be given in, with the factor to the base unit (s, kV, m)."""

_SPELLINGS = {"sec": "s", "seconds": "s", "msec": "ms", "µs": "us", "μs": "us", "µm": "um", "μm": "um"}
_SPELLINGS |= {"micron": "um", "volt": "V", "volts": "V", "kilovolt": "kV"}
TIME_NAMES = ("t", "time", "zeit", "timestamp")
"""Names a time column answers to (its unit apart: ``t_ms``, ``Time (s)``)."""
_EXACT = {"t": TIME_NAMES, "u": ("u",), "x": ("x",)}
_WORDS = {
    "t": ("time", "zeit"),
    "u": ("voltage", "spannung", "hv"),
    "x": ("displacement", "laser", "position", "distance", "weg", "auslenkung", "deflection", "stroke"),
}
_WHAT = {"t": "time", "u": "voltage", "x": "displacement"}
_BRACKET = re.compile(r"^(.*?)\s*[(\[]\s*([^\W\d_][\w%./]{0,4}|%)\s*[)\]]\s*$")  # a unit: one word of 1-5 chars
_SUFFIX = re.compile(r"^(.+?)_([^\W\d_]+)$")


def _unit_key(unit: str) -> str | None:
    """The canonical spelling of a unit any quantity may have (``KV`` -> ``kV``, ``µm`` -> ``um``), or None."""
    u = unit.strip()
    u = _SPELLINGS.get(u, _SPELLINGS.get(u.lower(), u))
    for units in UNITS.values():
        for key in units:
            if key.lower() == u.lower():
                return key
    return None


def split_unit(name: str) -> tuple[str, str | None]:
    """A column name's quantity and its unit: ``Time (s)``, ``x [mm]`` (one word of at most 5 characters in
    brackets: ``Laser (Keyence)`` names no unit) and ``t_ms``, ``u_kV`` (a known unit after the last ``_``)."""
    m = _BRACKET.match(name)
    if m and m.group(1).strip():
        return m.group(1).strip(), m.group(2).strip()
    m = _SUFFIX.match(name)
    if m and _unit_key(m.group(2)) is not None:
        return m.group(1), m.group(2)
    return name.strip(), None


def case_roles(axes: Sequence[str]) -> list[str]:
    """The roles of a case's records: ``t, u, x`` for one axis, ``t, u_<a>, x_<a>, ...`` for several."""
    return ["t", "u", "x"] if len(axes) == 1 else ["t", *(f"{q}_{a}" for a in axes for q in "ux")]


def parse_columns(spec: str | None, roles: Sequence[str]) -> dict[str, str | int]:
    """``--columns t=0,u=2,x=Laser (mm)`` as role -> name or 0-based index (a name may hold commas, not ``,word=``)."""
    if not spec or not spec.strip():
        return {}
    allowed = f"the roles are {', '.join(roles)}; give ROLE=NAME or ROLE=INDEX (from 0), e.g. t=0,u=1,x=2"
    out: dict[str, str | int] = {}
    for part in re.split(r",\s*(?=[A-Za-z_]\w*\s*=)", spec.strip()):
        role, eq, value = part.partition("=")
        role, value = role.strip(), value.strip()
        if len(value) > 1 and value[0] == value[-1] and value[0] in "'\"":
            value = value[1:-1]
        if not eq or not value:
            raise DataError(f"--columns {spec!r}: {part.strip()!r} is not ROLE=NAME or ROLE=INDEX; {allowed}")
        if role not in roles:
            raise DataError(f"--columns {spec!r}: no role {role!r}; {allowed}")
        if role in out:
            raise DataError(f"--columns {spec!r}: {role} is given twice")
        out[role] = int(value) if value.isdigit() else value
    return out


def _last(lab: LabFile, name: str) -> str:
    """A name's last part: a TDMS channel of ``group/channel``, a field of ``rec.x``, a signal of a model path (a
    text table's names are kept whole)."""
    if lab.what == "column":
        return name
    parts = re.split(r"[/\\.]" if lab.what == "variable" else "/", name.strip().strip("\"'"))
    return parts[-1].strip().strip("\"'")


def _words(text: str) -> set[str]:
    return set(re.findall(r"[^\W\d_]+", text.lower()))


def _by_name(lab: LabFile, role: str, value: str) -> int:
    """The column ``--columns role=value`` names: exactly, as an alias, then ignoring case, then without its unit."""
    tries = (
        lambda n: n == value,
        lambda n: n.lower() == value.lower(),
        lambda n: split_unit(n)[0].lower() == value.lower(),
    )
    for k, match in enumerate(tries):
        hits = [i for i, n in enumerate(lab.names) if match(n)]
        if len(hits) > 1:
            raise DataError(
                f"{lab.path}: --columns {role}={value}: {len(hits)} {lab.what}s are named so (indices "
                f"{', '.join(map(str, hits))}); give the index (from 0)"
            )
        if hits:
            return hits[0]
        if k == 0 and value in lab.aliases:
            return lab.aliases[value]
    raise DataError(
        f"{lab.path}: --columns {role}={value}: no {lab.what} named {value!r}; the {lab.what}s are "
        f"{lab.listing()} (give a name or an index from 0)"
    )


def _given(lab: LabFile, role: str, value: str | int) -> int:
    if isinstance(value, int):
        if value >= len(lab.names):
            raise DataError(
                f"{lab.path}: --columns {role}={value}: the file has {len(lab.names)} {lab.what}s (indices 0 to "
                f"{len(lab.names) - 1}): {lab.listing()}"
            )
        return value
    return _by_name(lab, role, value)


def _candidates(lab: LabFile, role: str, tier: int, taken: set[int]) -> list[int]:
    """Columns that could be ``role`` by their name: 0 the name itself (``t``, ``Time (s)``, ``u_x``), 1 a role word
    in the name's last part (``Voltage (kV)``; with several axes, the axis's name too), 2 one anywhere in the name."""
    q, _, axis = role.partition("_")
    out = []
    for i, name in enumerate(lab.names):
        if i in taken or not name:
            continue
        base = split_unit(_last(lab, name))[0].lower().replace(" ", "_")
        if tier == 0:
            ok = base in _EXACT[q] if not axis or q == "t" else base == role.lower()
        else:
            words = _words(split_unit(_last(lab, name) if tier == 1 else name)[0])
            ok = bool(words & set(_WORDS[q])) and (not axis or axis.lower() in words)
        if ok:
            out.append(i)
    return out


def resolve_columns(
    lab: LabFile, roles: Sequence[str], given: Mapping[str, str | int]
) -> tuple[int | None, dict[str, int]]:
    """The column of t (None when every u and x column carries its own time) and of each other role; one DataError
    naming the file, the role and what is allowed when a role is missing, ambiguous or shares a column."""
    found: dict[str, int | None] = {r: _given(lab, r, v) for r, v in given.items()}
    for tier in range(3):
        for role in roles:
            if role in found:
                continue
            hits = _candidates(lab, role, tier, {i for i in found.values() if i is not None})
            if len(hits) > 1:
                names = ", ".join(f"{i} {lab.names[i]!r}" for i in hits)
                raise DataError(
                    f"{lab.path}: {len(hits)} {lab.what}s could be {role} ({_WHAT[role[0]]}): {names}; choose one "
                    f"with --columns {role}=NAME|INDEX"
                )
            if hits:
                found[role] = hits[0]
    signals = [found.get(r) for r in roles if r != "t"]
    if "t" not in found and signals and all(i is not None and i in lab.times for i in signals):
        found["t"] = None  # the signals' own time base (dSPACE X, a TDMS waveform)
    missing = [r for r in roles if r not in found]
    if missing:
        example = ",".join(f"{r}={k}" for k, r in enumerate(roles))
        if not lab.header:
            raise DataError(f"{lab.path}: has no header row; give every column by index: --columns {example}")
        raise DataError(
            f"{lab.path}: missing {lab.what}(s) {', '.join(missing)}; needs {', '.join(roles)} (t/time in s, "
            f"u/voltage, x/displacement/laser; a unit in the name: t_ms, 'Voltage (kV)', 'x [mm]'); the "
            f"{lab.what}s are {lab.listing()}; or map them: --columns {example}"
        )
    used = [i for i in found.values() if i is not None]
    for i in {i for i in used if used.count(i) > 1}:
        both = [r for r, j in found.items() if j == i]
        raise DataError(f"{lab.path}: {lab.what} {i} {lab.names[i]!r} is given for {' and '.join(both)}; one each")
    return found["t"], {r: i for r, i in found.items() if r != "t" and i is not None}


def unit_scale(lab: LabFile, role: str, index: int, default: str | None = None) -> float:
    """The factor from column ``index``'s unit to the base unit of ``role`` (s, kV, m): the file's unit, else the
    name's, else ``default`` (seconds for t)."""
    q = role[0]
    units = UNITS[q]
    name = lab.names[index]
    unit = lab.units.get(index) or split_unit(name)[1]
    if unit is None:
        return units[default] if default is not None else 1.0
    key = _unit_key(unit)
    if key in units:
        return units[key]
    hint = "; convert the sensor's voltage to a displacement first" if q == "x" and key in UNITS["u"] else ""
    raise DataError(
        f"{lab.path}: {lab.what} {name!r} ({role}, {_WHAT[q]}) is in {unit!r}; {role} may be in "
        f"{', '.join(units)}{hint or ' (or map another column to it with --columns)'}"
    )
