"""Write the generated reference pages of the docs site: the command line (from the Typer app, by Typer's own
``utils docs``), the case config (from the pydantic schema of ``CaseConfig``) and the floors of the package (from
the import-linter ``layers`` contract in pyproject.toml, which `lint-imports` enforces), into docs/reference/.

Run by docs/build.sh before mkdocs; the pages are not kept in the repository."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, from PyPI (the docs extra)
    import tomli as tomllib

from dea_cli.config.case import CaseConfig

OUT = Path(__file__).resolve().parent / "reference"
ROOT = OUT.parent.parent


def _type(prop: dict[str, Any]) -> str:
    """A field's type in words: a section name, a type, a list of them, or the choices."""
    if "$ref" in prop:
        return f"[{prop['$ref'].rsplit('/', 1)[-1]}](#{prop['$ref'].rsplit('/', 1)[-1].lower()})"
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "const" in prop:
        return f"`{prop['const']}`"
    if "anyOf" in prop:
        return " or ".join(_type(p) for p in prop["anyOf"] if p.get("type") != "null") + " (optional)"
    if prop.get("type") == "array":
        items = prop.get("items") or prop.get("prefixItems")
        inner = _type(items) if isinstance(items, dict) else ", ".join(_type(i) for i in items or [])
        return f"list of {inner}" if isinstance(items, dict) else f"[{inner}]"
    if prop.get("type") == "object" and isinstance(prop.get("additionalProperties"), dict):
        return f"mapping of names to {_type(prop['additionalProperties'])}"
    return str(prop.get("type", "any"))


def _bounds(prop: dict[str, Any]) -> str:
    marks = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
    return ", ".join(f"{m} {prop[k]:g}" for k, m in marks.items() if k in prop)


def _section(name: str, schema: dict[str, Any]) -> list[str]:
    lines = [f"## {name}", "", " ".join((schema.get("description") or "").split()).replace("[", "\\["), ""]
    lines += ["| field | type | default | what it is |", "|---|---|---|---|"]
    required = set(schema.get("required", []))
    for field, prop in schema.get("properties", {}).items():
        default = "required" if field in required else f"`{json.dumps(prop.get('default'))}`"
        if len(default) > 40:
            default = "(a section; see its table)"
        what = " ".join((prop.get("description") or "").split()).replace("|", "\\|").replace("[", "\\[")
        bounds = _bounds(prop)
        lines.append(f"| `{field}` | {_type(prop)} | {default} | {what}{' (' + bounds + ')' if bounds else ''} |")
    return [*lines, ""]


def config_reference() -> str:
    """Every section of a case config with its fields, types, defaults and descriptions."""
    schema = CaseConfig.model_json_schema()
    head = [
        "# Config reference",
        "",
        "Generated from the pydantic schema of `CaseConfig` (`dea schema` prints it as JSON Schema). Units are SI "
        "with voltages in kV: x in m, force in N, mass in kg, time in s. Unknown fields are refused.",
        "",
    ]
    body = _section("CaseConfig", schema)
    for name, sub in sorted(schema.get("$defs", {}).items()):
        body += _section(name, sub)
    return "\n".join(head + body)


def _summary(name: str) -> str:
    """The first sentence of the docstring of package or module ``dea_cli.<name>``."""
    pkg = ROOT / "dea_cli" / name
    path = pkg / "__init__.py" if pkg.is_dir() else pkg.with_suffix(".py")
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split()).replace("``", "`")
    sentence = re.split(r"\. (?=[A-Z`])", first)[0].rstrip(".")
    return sentence if len(sentence) <= 90 else re.split(r": |; ", sentence)[0]


def floors_diagram() -> str:
    """The floors of ``dea_cli``, top to bottom, as the ``layers`` contract orders them: each imports only the
    floors below it; packages on one floor (``|``) do not import each other."""
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    layers = next(c for c in contracts if c["type"] == "layers")["layers"]
    width = max(len(n.strip()) for layer in layers for n in layer.split("|"))
    lines = ["```text"]
    for depth, layer in enumerate(layers):
        names = [n.strip() for n in layer.split("|")]
        bar = "    " if depth == 0 else "  v "
        lines.append(bar + "  |  ".join(names))
        for n in names:
            lines.append(f"      {n:<{width}}  {_summary(n)}")
    return "\n".join([*lines, "```", ""])


def main() -> None:
    OUT.mkdir(exist_ok=True)
    (OUT / "floors.md").write_text(floors_diagram())
    (OUT / "config.md").write_text(config_reference())
    cli = OUT / "cli.md"
    subprocess.run(
        [sys.executable, "-m", "typer", "dea_cli.cli", "utils", "docs", "--name", "dea", "--output", str(cli)],
        check=True,
        capture_output=True,
    )
    cli.write_text(
        "# CLI reference\n\nGenerated from the `dea` command line (Typer's `utils docs`).\n\n"
        + cli.read_text().replace("# `dea`", "## `dea`", 1).replace("\n## `dea ", "\n### `dea ")
    )


if __name__ == "__main__":
    main()
