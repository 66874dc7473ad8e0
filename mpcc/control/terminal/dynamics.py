"""The dynamics the terminal ingredients are computed for, as an :class:`mpcc.Model`."""

from __future__ import annotations

from ..._validate import ArgumentTypeError

__all__ = ["as_model"]


def as_model(f, nx, nu):
    """``f`` as a :class:`mpcc.Model` with ``nx`` states and ``nu`` inputs.

    Parameters
    ----------
    f : mpcc.Model or callable
        A model, or a plain ``f(x, u)`` written with CasADi operations (wrapped
        by :meth:`mpcc.Model.from_function`, which traces it once).
    nx, nu : int
        Sizes implied by the equilibrium ``(x_eq, u_eq)``.

    Returns
    -------
    Model

    Raises
    ------
    ArgumentTypeError
        ``f`` is neither.
    ValueError
        Sizes disagree, or ``f`` cannot be traced on CasADi symbols.
    """
    from ..models import Model

    if isinstance(f, Model):
        if (f.nx, f.nu) != (nx, nu):
            raise ValueError(f"the model has (nx, nu) = ({f.nx}, {f.nu}) but x_eq has {nx} and u_eq {nu} entries")
        return f
    if not callable(f):
        raise ArgumentTypeError(f"f must be a callable f(x, u) or an mpcc Model, got {type(f).__name__}")
    try:
        return Model.from_function(f, nx, nu)
    except ValueError as exc:
        raise ValueError(f"f(x, u) must be written with CasADi operations for x of size nx={nx} (from x_eq) "
                         f"and u of size nu={nu} (from u_eq): {exc}") from exc
