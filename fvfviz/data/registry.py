"""The real models of :mod:`fvfviz.datasets`: which ship in the package and which are fetched, with
the name, SHA-256 and URL of each original file (terms and origins: ``SOURCES.md`` beside this
file). Standard library only.

The SHA-256 are those of the files fvfviz was built and tested with; they were checked to be the
bytes of the files at the pinned commits of the URLs (the Git blob hashes of the same files in
those repositories' history agree).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from .._fetch import Source

__all__ = ["MODELS", "Model", "Process"]

#: How a model's arrays are made from its mesh file (``fvfviz/data/make.py``): ``"as_stored"``
#: keeps the file's vertices and triangles; ``"merge_duplicates"`` merges coincident vertices
#: (OBJ texture seams) first; ``"decimate"`` also decimates (quadric, to 20% of the faces) and
#: keeps the largest piece (the bunny).
Process = Literal["as_stored", "merge_duplicates", "decimate"]

_PYFM = ("https://raw.githubusercontent.com/RobinMagnet/pyFM/"
         "d1fedd87c5f2b4d2fe1cb8600953321f4e9d43c5/examples/data/")
_COMMON3D = ("https://raw.githubusercontent.com/alecjacobson/common-3d-test-models/"
             "29339feae9a77dbd839d0a83f8349c2e7f978c8f/data/")


@dataclass(frozen=True)
class Model:
    """One real model.

    Attributes
    ----------
    description : str
        One line for :data:`fvfviz.datasets.MODELS`.
    mesh : Source
        Its mesh file.
    process : Process
        How the arrays are made from the mesh file.
    shipped : bool
        Whether its ``.npz`` ships in the package (terms permitting redistribution); else it is
        fetched on first use into the cache.
    maps : Mapping[str, Source]
        Point-to-point maps to other models, by target name (text files, one 0-based target
        vertex per line, one line per vertex of this model).
    """

    description: str
    mesh: Source
    process: Process = "as_stored"
    shipped: bool = False
    maps: Mapping[str, Source] = field(default_factory=dict)

    @property
    def sources(self) -> tuple[Source, ...]:
        """The mesh file, then the map files (by target name)."""
        return (self.mesh, *(self.maps[t] for t in sorted(self.maps)))


MODELS: Mapping[str, Model] = MappingProxyType({
    "spot": Model(
        "Keenan Crane's cow, closed genus 0, near bilateral symmetry; shipped (CC0)",
        Source("spot.obj", "0738b5e8608fed74e5e8c7aa8dd0af97b4b74f9f6cbf7aac84cd7e40b2e44a75"),
        process="merge_duplicates", shipped=True),
    "bunny": Model(
        "the Stanford bunny, decimated to 7016 vertices, with the scan's holes; fetched on first "
        "use (research use, Stanford Computer Graphics Laboratory)",
        Source("stanford-bunny.obj",
               "1eb35d1e21ce99e5ce911353b6be278990713448dd9e8f5c9387f9de39b32205",
               _COMMON3D + "stanford-bunny.obj"),
        process="decimate"),
    "camel-gallop-01": Model(
        "a camel in gallop, pose 1 (near-isometric to pose 3); fetched on first use (research "
        "use, Sumner & Popović 2004)",
        Source("camel-gallop-01.off",
               "09eb3b2de5eaa6d6cf1025e677a27604ffd027c634e34cb33410331a8fd82eee",
               _PYFM + "camel_gallop/camel-gallop-01.off")),
    "camel-gallop-03": Model(
        "the same camel, pose 3, with its correspondence to pose 1; fetched on first use "
        "(research use, Sumner & Popović 2004)",
        Source("camel-gallop-03.off",
               "a01880ae7006821dfb861e6cfe169fd313f89cb5b5f409ea30856f70a5d3092a",
               _PYFM + "camel_gallop/camel-gallop-03.off"),
        maps={"camel-gallop-01": Source(
            "camel-3_to_1", "6bb118236686c8b7110f0d2481c88b16d024f7b7d4cb400c2a499189b37bd16b",
            _PYFM + "camel_gallop/maps/3_to_1")}),
    "cat-00": Model(
        "a TOSCA-style cat; fetched on first use (research use, TOSCA)",
        Source("cat-00.off", "359d02a6b59a74a12eee396717d66169ae6375954c756a26f54b957881619016",
               _PYFM + "cat-00.off")),
    "lion-00": Model(
        "a TOSCA-style lion, with its correspondence to cat-00; fetched on first use (research "
        "use, TOSCA)",
        Source("lion-00.off", "e2399470274687aaa317e3ccf546e11a13392a7f6058648494875d07ee3d644f",
               _PYFM + "lion-00.off"),
        maps={"cat-00": Source(
            "lion2cat", "d705e0748d1dfc4dab90aa3060e44d05b4769598888a25eda4d5f0798d37ab3c",
            _PYFM + "lion2cat")}),
})
