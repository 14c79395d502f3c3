"""#29.11: docs/paraview.rst's set-up works from any install: the folder to put on PYTHONPATH is
the one ``fvfviz plugin`` prints the plugin in (it holds the sitecustomize.py the docs rely on),
not a path into a source checkout."""

from __future__ import annotations

from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "paraview.rst"


def test_paraview_docs_use_the_plugin_command() -> None:
    text = DOC.read_text()
    assert "/path/to" not in text
    assert 'export PYTHONPATH="$(dirname "$(fvfviz plugin)")"' in text


def test_the_printed_folder_holds_the_plugin_and_sitecustomize() -> None:
    from fvfviz.cli import plugin_path

    folder = plugin_path().parent
    assert (folder / "fvfviz_paraview.py").is_file()
    assert "getargspec" in (folder / "sitecustomize.py").read_text()
