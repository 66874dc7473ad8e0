"""The Examples sections of the geometry, density, coverage and Proposition 1 modules run."""

import doctest

import pytest

import mpcc.coverage
import mpcc.density
import mpcc.geometry
import mpcc.proposition1


@pytest.mark.parametrize("module", [mpcc.geometry, mpcc.density, mpcc.coverage, mpcc.proposition1])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
