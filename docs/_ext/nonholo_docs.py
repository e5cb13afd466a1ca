"""Sphinx extension of the nonholo_ctrl docs: pages generated from the code, so they cannot drift from it.

``.. nonholo-cli::``
    the reference of every ``nonholo-ctrl`` command, walked from ``nonholo_ctrl.cli.build_parser()`` (usage,
    description, one row per argument with its default and choices), sub-commands nested as sections.
``.. nonholo-params:: [NAME ...]``
    one table per registered law and plant (:mod:`nonholo_ctrl.registry`): every
    :class:`~nonholo_ctrl.description.Param` with its default, unit, admissible range, kind and description;
    all laws and plants when no name is given.

The API page of every registered law and plant class gets its table too (an ``autodoc-process-docstring`` hook).
"""

from __future__ import annotations

import argparse
import re
from typing import ClassVar

import numpy as np
from docutils import nodes
from docutils.parsers.rst import Directive, directives
from docutils.statemachine import StringList

__all__ = ["setup"]


def _table(header: list[str], rows: list[list[nodes.Node | str]], widths: list[int]) -> nodes.table:
    """A docutils table; a str cell becomes a paragraph of plain text (never parsed as markup)."""
    table = nodes.table(classes=["nonholo-table"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths:
        group += nodes.colspec(colwidth=w)

    def row(cells) -> nodes.row:
        out = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += nodes.paragraph("", "", cell if isinstance(cell, nodes.Node) else nodes.Text(cell))
            out += entry
        return out

    head = nodes.thead()
    head += row(header)
    body = nodes.tbody()
    for r in rows:
        body += row(r)
    group += head
    group += body
    return table


def _literal(text: str) -> nodes.literal:
    return nodes.literal(text, text)


def _section(document, title: str, ident: str) -> nodes.section:
    section = nodes.section(ids=[nodes.make_id(ident)], names=[nodes.fully_normalize_name(ident)])
    section += nodes.title(title, title)
    document.note_implicit_target(section, section)
    return section


# -- the registry's parameter tables ----------------------------------------------------------------------------

def _format_default(value: object) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if value is None:
        return "None"
    return repr(value)


def param_rows(spec) -> list[list[nodes.Node | str]]:
    """One row per parameter of a law or plant spec: name, default, unit, range, kind, description."""
    rows = []
    for p in spec.params.values():
        default = "required" if p.required else _format_default(p.default)
        rng = p.describe_bounds() + (", integer" if p.integer else "")
        rows.append([_literal(p.name), _literal(default), p.unit or "—", rng, p.kind, p.description])
    return rows


def param_table(spec) -> nodes.table:
    """The parameter table of one law or plant spec."""
    return _table(["parameter", "default", "unit", "range", "kind", "description"], param_rows(spec),
                  [12, 14, 8, 10, 8, 48])


def _all_specs() -> dict:
    from nonholo_ctrl.registry import LAWS, PLANTS

    return {**{f"law:{n}": s for n, s in LAWS.items()}, **{f"plant:{n}": s for n, s in PLANTS.items()}}


class ParamsDirective(Directive):
    """``.. nonholo-params:: [law:NAME | plant:NAME ...]`` (``:plain:`` for the table alone, no headings)."""

    optional_arguments = 20
    option_spec: ClassVar[dict] = {"plain": directives.flag}
    has_content = False

    def run(self) -> list[nodes.Node]:
        specs = _all_specs()
        wanted = self.arguments or list(specs)
        unknown = [w for w in wanted if w not in specs]
        if unknown:
            raise self.error(f"nonholo-params: unknown {unknown}; known: {sorted(specs)}")
        if "plain" in self.options:
            return [param_table(specs[w]) for w in wanted]
        out: list[nodes.Node] = []
        for key in wanted:
            spec = specs[key]
            kind, name = key.split(":")
            section = _section(self.state.document, f"{name} ({kind})", f"params-{kind}-{name}")
            cls = f"{spec.cls.__module__}.{spec.cls.__qualname__}"
            text = StringList([f"{spec.summary[0].upper()}{spec.summary[1:]}: :class:`~{cls}`."], source=key)
            para = nodes.paragraph()
            self.state.nested_parse(text, self.content_offset, para)
            section += para.children
            if kind == "law":
                extra = f"Drives {', '.join(spec.plants)}; default sampling period {spec.dt:g} s."
                section += nodes.paragraph(extra, extra)
            section += param_table(spec)
            out.append(section)
        return out


def add_param_table(app, what: str, name: str, obj, options, lines: list[str]) -> None:
    """Append the registry's parameter table to the docstring of every registered law and plant class."""
    if what != "class":
        return
    for key, spec in _all_specs().items():
        if spec.cls is obj:
            lines.extend(["", ".. rubric:: Registry parameters", "",
                          f"Registered as ``{key.split(':')[1]}`` in :mod:`nonholo_ctrl.registry` "
                          "(the keyword defaults of the constructor):", "", f".. nonholo-params:: {key}",
                          "   :plain:", ""])


# -- plain-text docstrings ----------------------------------------------------------------------------------------

_LITERAL = re.compile(r"(``.+?``|`[^`]+`)")
_SHAPE_STAR = re.compile(r"(?<=\()\*|(?<=, )\*(?=[A-Za-z_])")


def _escape(text: str) -> str:
    return _SHAPE_STAR.sub(r"\\*", text.replace("|", "\\|"))


def escape_bars(app, what: str, name: str, obj, options, lines: list[str]) -> None:
    """Escape what plain-text docstrings mean literally, outside literals: ``|`` (absolute values and norms written
    |v|, ||x||, which reST would read as substitution references; the package uses none) and the ``*`` of shapes
    such as (*batch, n) or (M, *batch) (reST would open an emphasis)."""
    for i, line in enumerate(lines):
        if "|" in line or "*" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(p if j % 2 else _escape(p) for j, p in enumerate(parts))


# -- the command line ---------------------------------------------------------------------------------------------

def _subparsers(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(name, help, parser) of the sub-commands of ``parser``, in declaration order."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                out.append((name, helps.get(name, ""), sub))
    return out


def argument_rows(parser: argparse.ArgumentParser) -> list[list[nodes.Node | str]]:
    """One row per argument (not the sub-command selector): flags or name, metavar, default, help."""
    formatter = parser._get_formatter()
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._SubParsersAction, argparse._HelpAction)):
            continue
        names = ", ".join(action.option_strings) or action.dest
        if action.option_strings and action.nargs != 0:
            names += " " + formatter._format_args(action, formatter._get_default_metavar_for_optional(action))
        help_text = formatter._expand_help(action) if action.help else ""
        if action.choices is not None and not isinstance(action.choices, dict):
            help_text += (" " if help_text else "") + "Choices: " + ", ".join(str(c) for c in action.choices) + "."
        default = action.default
        shown = "" if default in (None, argparse.SUPPRESS, False) or action.nargs == 0 else repr(default)
        if action.required:
            shown = "required"
        rows.append([_literal(names), _literal(shown) if shown else "", help_text])
    return rows


def command_section(document, path: list[str], parser: argparse.ArgumentParser, help_text: str) -> nodes.section:
    """The section of one command: usage, description, arguments, then its sub-commands."""
    title = " ".join(path)
    section = _section(document, title, "cli-" + "-".join(path))
    if help_text:
        section += nodes.paragraph(help_text, help_text)
    usage = parser.format_usage().strip()
    section += nodes.literal_block(usage, usage, language="text")
    if parser.description and len(path) > 1:
        section += nodes.paragraph(parser.description, parser.description)
    rows = argument_rows(parser)
    if rows:
        section += _table(["argument", "default", "description"], rows, [28, 14, 58])
    for name, sub_help, sub in _subparsers(parser):
        section += command_section(document, [*path, name], sub, sub_help)
    return section


class CliDirective(Directive):
    """``.. nonholo-cli::``: the reference of ``nonholo-ctrl`` and every sub-command."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from nonholo_ctrl.cli import build_parser

        parser = build_parser()
        root = command_section(self.state.document, [parser.prog], parser, "")
        return list(root.children[1:])   # the page gives the title; the command sections follow


def setup(app) -> dict:
    """Register the directives and the docstring hook."""
    app.add_directive("nonholo-cli", CliDirective)
    app.add_directive("nonholo-params", ParamsDirective)
    app.connect("autodoc-process-docstring", escape_bars, priority=400)
    app.connect("autodoc-process-docstring", add_param_table, priority=600)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
