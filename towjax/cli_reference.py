"""The option tables of ``docs/cli.md``, generated from the command line's own declarations.

``render()`` returns, for ``towjax`` and each of its commands, every argument and option with the
text ``towjax <command> --help`` prints (Typer's help records), and for ``towjax stability`` the
flags each registered system's diagram adds (``StabilityDiagram.options`` and its variant).
``python docs/make_cli_options.py`` writes it into docs/cli.md between the ``BEGIN``/``END``
markers below; ``tests/repo/test_docs.py`` fails while the committed block differs. Nothing here
writes a file.
"""

from __future__ import annotations

import click
import typer

from towjax.cli import app

__all__ = ["BEGIN", "COMMAND", "END", "render", "replace_block"]

COMMAND = "python docs/make_cli_options.py"
BEGIN = f"<!-- BEGIN generated option tables: {COMMAND}; do not edit by hand -->"
END = "<!-- END generated option tables -->"


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _table(command: click.Command) -> list[str]:
    ctx = click.Context(command, info_name=command.name)
    rows = [p.get_help_record(ctx) for p in command.params]
    rows = [r for r in rows if r is not None]
    if not rows:
        return ["(no options)", ""]
    out = ["| argument / option | meaning |", "|---|---|"]
    out += [f"| `{_cell(name)}` | {_cell(help_text) or '-'} |" for name, help_text in rows]
    return [*out, ""]


def _diagram_rows() -> list[str]:
    from towjax.core import registry

    rows = []
    for name in registry.names():  # the package's own systems (not a test system registered in the process)
        if not registry.get(name).registering_module.startswith("towjax."):
            continue
        diagram = registry.get(name).diagram
        if diagram is None:
            continue
        flags = [(diagram.variant_name, tuple(diagram.variants), diagram.variant_default, diagram.variant_help)]
        flags += [(o.name, o.choices, o.default, o.help) for o in diagram.options]
        for flag, choices, default, help_text in flags:
            text = f"{help_text} (default: {default})" if help_text else f"default: {default}"
            values = "\\|".join(choices)
            rows.append(f"| `{name}` | `--{flag} {values}` | {_cell(text)} |")
    if not rows:
        return []
    head = ["The flags a system's diagram adds (`towjax stability --system NAME --system-options` lists them):", ""]
    return [*head, "| system | flag | meaning |", "|---|---|---|", *rows, ""]


def render() -> str:
    """The generated block: ``towjax``'s options, then each command's, in the order of ``--help``."""
    group = typer.main.get_command(app)
    out = [BEGIN, "", "### towjax", "", _cell(group.help or ""), ""]
    out += _table(group)
    for name, command in group.commands.items():  # type: ignore[attr-defined]
        out += [f"### towjax {name}", "", _cell(command.short_help or command.help or ""), ""]
        out += _table(command)
        if name == "stability":
            out += _diagram_rows()
    return "\n".join([*out, END])


def replace_block(page: str) -> str:
    """``page`` with its generated block replaced by ``render()`` (ValueError without the markers)."""
    start, end = page.find(BEGIN), page.find(END)
    if start < 0 or end < start:
        raise ValueError(f"the page has no generated block ({BEGIN!r} ... {END!r})")
    return page[:start] + render() + page[end + len(END) :]
