"""A sphinx-gallery scraper for scripts that write their figures as PNG files.

The gallery scripts are plain scripts: they save PNGs into ``$FVFVIZ_FIGURE_DIR``. After each
code block this scraper copies the PNGs that appeared (or changed) there into the gallery.
"""

from __future__ import annotations

import shutil
from pathlib import Path


class FigureDirScraper:
    """Collect the PNGs a gallery script wrote into $FVFVIZ_FIGURE_DIR during a code block."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.seen: dict[Path, float] = {}

    def __repr__(self) -> str:  # stable, for sphinx's config cache
        return "FigureDirScraper"

    def __call__(self, block, block_vars, gallery_conf):
        from sphinx_gallery.scrapers import figure_rst

        new = []
        for png in sorted(self.folder.glob("*.png")):
            mtime = png.stat().st_mtime
            if self.seen.get(png) != mtime:
                self.seen[png] = mtime
                new.append(png)
        names = []
        for png, dest in zip(new, block_vars["image_path_iterator"], strict=False):
            shutil.copyfile(png, dest)
            names.append(dest)
        return figure_rst(names, gallery_conf["src_dir"])


