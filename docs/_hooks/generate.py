"""MkDocs hooks: the documentation's generated parts, made from the code at build time.

- ``reference/scenario.md`` and ``reference/scenario.schema.json``: every scenario table and key
  with its type, default, allowed values and description, from the pydantic models of
  :mod:`limbsim.model.tables` (the JSON Schema is for editors: point a TOML/JSON language server
  at it).
- ``reference/cli.md``: ``limbsim --help`` and every subcommand's ``--help``.
- In any page, a line ``{{ limbsim ARGS }}`` becomes that command's output, run at build time
  (so the tutorials' numbers are always the code's). ``{out:NAME}`` in ARGS is a fresh folder
  whose PNG files are published as ``generated/NAME/<file>``.

Nothing generated is committed; ``make docs`` runs ``mkdocs build --strict``.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shlex
import tempfile
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

COMMAND = re.compile(r"^\{\{ limbsim (?P<args>.+) \}\}$", re.MULTILINE)
OUT = re.compile(r"\{out:(?P<name>[a-z0-9-]+)\}")
_outputs: dict[str, str] = {}
_tmp = tempfile.TemporaryDirectory(prefix="limbsim-docs-")


def _run(args: str) -> str:
    """The stdout of ``limbsim ARGS`` (its {out:NAME} folders under the build's temporary dir)."""
    from limbsim.cli.main import main

    argv = [OUT.sub(lambda m: str(Path(_tmp.name) / m["name"]), a) for a in shlex.split(args)]
    buffer, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(errors):
        code = main(["-q", *argv])
    if code != 0:
        raise RuntimeError(f"docs: 'limbsim {args}' exited with {code}: {errors.getvalue()}")
    return buffer.getvalue().replace(_tmp.name, "out").rstrip()


def _scenario_reference() -> tuple[str, str]:
    from limbsim.model.scenario import Scenario

    schema = Scenario.model_json_schema()
    defs = schema.get("$defs", {})
    lines = ["# Scenario files", "",
             "A scenario is a TOML file (`limbsim scenarios NAME` prints a built-in one). Every "
             "table below is checked: an unknown key or a value outside its range is an error "
             "that names the key. Angles are in degrees at this edge, everything else in SI. "
             "This page is generated from the schema itself; the same schema as JSON Schema: "
             "[scenario.schema.json](scenario.schema.json).", ""]

    def kind(prop: dict[str, Any]) -> str:
        if "$ref" in prop:
            return "table " + prop["$ref"].rpartition("/")[2]
        if "anyOf" in prop:
            return " or ".join(kind(p) for p in prop["anyOf"] if p.get("type") != "null")
        if prop.get("type") == "array":
            return "array of " + kind(prop.get("items", {}))
        if "enum" in prop:
            return " | ".join(f"`{v}`" for v in prop["enum"])
        if "const" in prop:
            return f"`{prop['const']}`"
        if prop.get("type") == "object" and "additionalProperties" in prop:
            return "tables by name of " + kind(prop["additionalProperties"])
        return str(prop.get("type", "any"))

    def table(title: str, definition: dict[str, Any]) -> None:
        lines.extend([f"## {title}", "", definition.get("description", "").strip(), "",
                      "| key | type | default | allowed | description |",
                      "|---|---|---|---|---|"])
        required = set(definition.get("required", []))
        for key, prop in definition.get("properties", {}).items():
            default = "required" if key in required else (
                f"`{json.dumps(prop['default'])}`" if "default" in prop else "")
            cells = [f"`{key}`", kind(prop), default, str(prop.get("allowed", "")),
                     str(prop.get("description", ""))]
            lines.append("| " + " | ".join(c.replace("|", "\\|").replace("\n", " ")
                                            for c in cells) + " |")
        lines.append("")

    table("Scenario (the file's top level)", schema)
    for name in sorted(defs):
        table(name, defs[name])
    return "\n".join(lines), json.dumps(schema, indent=1)


def _cli_reference() -> str:
    from limbsim.cli.main import COMMANDS, build_parser

    parser = build_parser()
    lines = ["# Command line", "", "`limbsim --help`:", "", "```text", parser.format_help().rstrip(),
             "```", ""]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for command in COMMANDS:
        lines += [f"## limbsim {command.name}", "", "```text",
                  sub.choices[command.name].format_help().rstrip(), "```", ""]
    return "\n".join(lines)


def on_files(files: Files, config: Any) -> Files:
    scenario_md, schema = _scenario_reference()
    for uri, content in (("reference/scenario.md", scenario_md),
                         ("reference/scenario.schema.json", schema),
                         ("reference/cli.md", _cli_reference())):
        files.append(File.generated(config, uri, content=content))
    docs = Path(config["docs_dir"])
    for page in sorted(docs.rglob("*.md")):
        for match in COMMAND.finditer(page.read_text()):
            _outputs[match["args"]] = _run(match["args"])
    for png in sorted(Path(_tmp.name).rglob("*.png")):
        uri = "generated/" + png.relative_to(_tmp.name).as_posix()
        files.append(File.generated(config, uri, content=png.read_bytes()))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    return COMMAND.sub(lambda m: "```text\n" + _outputs[m["args"]] + "\n```", markdown)
