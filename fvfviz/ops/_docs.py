"""Text generated from the operations' specs: the README's table of filters and the docs'
*Operations* page (each option with its type, default, choices and help, and the name every
front end gives the operation). ``python -m fvfviz.ops._docs readme|rst`` prints either."""

from __future__ import annotations

import sys

from . import OPERATIONS
from .spec import Option, Spec

__all__ = ["front_end_names", "readme_table", "rst_page"]

README_START = "<!-- ops:start (generated from fvfviz.ops by python -m fvfviz.ops._docs readme) -->"
README_END = "<!-- ops:end -->"


def front_end_names(spec: Spec) -> dict[str, str]:
    """How each front end calls the operation."""
    single = spec.surfaces == ("mesh",)
    return {
        "function": f"fvfviz.{spec.name}",
        "filter": f"mesh.fvf_{spec.name}(...)" if spec.surfaces[0] == "mesh" else "(function only)",
        "cli": f"fvfviz {spec.name}" + (f" (also {', '.join(spec.aliases)})" if spec.aliases else ""),
        "paraview": spec.label,
        "batch": f"step {spec.name!r}" if single else "(not a batch step: needs several meshes)",
    }


def _call(spec: Spec) -> str:
    on_mesh = spec.surfaces[0] == "mesh"
    head = f"fvf_{spec.name}" if on_mesh else f"fvfviz.{spec.name}"
    args = [*spec.surfaces[1 if on_mesh else 0:], *spec.positional]
    return f"`{head}({', '.join(args)})`"


def readme_table() -> str:
    """The README's table: one row per operation (its call and its summary)."""
    rows = ["| filter (PolyData) | what it computes |", "|---|---|"]
    for op in OPERATIONS.values():
        rows.append(f"| {_call(op.spec)} | {op.spec.summary} |")
    return "\n".join([README_START, *rows, README_END])


def _rst(text: str) -> str:
    """Text for reStructuredText: ``|`` would open a substitution, ``*`` emphasis."""
    return text.replace("|", "\\|").replace("*", "\\*")


def _default(o: Option) -> str:
    if o.default is None:
        return "required" if not (o.optional or o.kind == "object") else "none"
    return f"``{o.default!r}``"


def rst_page() -> str:
    """The docs' *Operations* page."""
    out = ["Operations", "==========", "",
           "Every operation below is one implementation in :mod:`fvfviz.ops`, reached by the "
           "same name from every front end (this page is generated from the operations' "
           "specs).", ""]
    for op in OPERATIONS.values():
        s = op.spec
        out += [f".. _op-{s.name}:", "", s.name, "-" * len(s.name), "", _rst(s.summary), ""]
        names = front_end_names(s)
        out += [f"- {k}: ``{v}``" for k, v in names.items()] + [""]
        if s.inputs:
            out += ["Inputs:", ""]
            out += [f"- ``{i.name}`` ({i.kind.replace('_', ' ')}"
                    f"{'' if i.required else ', optional'}): {_rst(i.help)}" for i in s.inputs]
            out += [""]
        if s.options:
            out += [".. list-table::", "   :header-rows: 1", "   :widths: 18 10 14 58", "",
                    "   * - option", "     - type", "     - default", "     - meaning"]
            for o in s.options:
                meaning = _rst(o.help) + (f" One of {', '.join(o.choices)}." if o.choices else "")
                out += [f"   * - ``{o.name}``", f"     - {o.kind}", f"     - {_default(o)}",
                        f"     - {meaning}"]
            out += [""]
        out += ["Outputs:", ""]
        out += [f"- ``{x.name}`` ({x.where} data): {_rst(x.help)}" for x in s.outputs] + [""]
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover - a text generator
    what = sys.argv[1] if len(sys.argv) > 1 else "readme"
    sys.stdout.write((readme_table() if what == "readme" else rst_page()) + "\n")
