"""Experiments built on the package: Section 6 of the paper (:mod:`.paper`)."""

from .paper import PaperSetup, paper_setup, reproduce_paper

__all__ = ["PaperSetup", "paper_setup", "reproduce_paper"]
