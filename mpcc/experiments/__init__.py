"""Experiments built on the package: Section 6 of the paper (:mod:`.paper`), run specs
(:mod:`.spec`, the TOML schema of ``python -m mpcc run``) and studies on Dask (:mod:`.sweep`)."""

from .paper import PaperSetup, paper_setup, reproduce_paper

__all__ = ["PaperSetup", "paper_setup", "reproduce_paper"]
