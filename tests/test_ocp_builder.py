"""The transcription's row builder: ``upper_linear`` (A read numerically) against ``upper`` (symbolic).

``_Builder.upper_linear`` classifies the rows of ``A v <= b`` from A itself: it must give the
bounds, the rows, their order and their expressions that ``_Builder.upper`` gives for the same
constraint from its Jacobian, bit for bit, so that the state and input constraints of every
controller are the problem they were.
"""

import casadi as ca
import numpy as np
import pytest

from mpcc.control.ocp import _Builder


def _both(A, b, n_other=2):
    """Builders after ``A v <= b`` by ``upper`` and by ``upper_linear`` (another block first)."""
    out = []
    for linear in (False, True):
        B = _Builder()
        B.var("other", n_other)
        v, iv = B.var("v", A.shape[1])
        if linear:
            B.upper_linear(A, v, iv, b, "test rows")
        else:
            B.upper(A @ v, b, [v], [iv], "test rows")
        out.append(B)
    return out


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("seed", range(12))
def test_upper_linear_is_upper_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 7), rng.integers(1, 5)
    A = rng.standard_normal((n, m)) * (rng.random((n, m)) < 0.45)    # rows with 0, 1 or more entries
    if n > 1:
        A[0] = 0.0
        A[1] = 0.0
        A[1, rng.integers(m)] = rng.choice([-2.5, 1e-13, 3.0])        # a single entry, maybe negligible
    b = rng.uniform(0.1, 2.0, n)
    symbolic, numeric = _both(A, b)
    for key in ("lbx", "ubx"):
        assert _same(np.concatenate(getattr(symbolic, key)), np.concatenate(getattr(numeric, key)))
    for key in ("lbg", "ubg"):
        assert _same(np.concatenate(getattr(symbolic, key) or [np.zeros(0)]),
                     np.concatenate(getattr(numeric, key) or [np.zeros(0)]))
    assert symbolic.eq == numeric.eq
    g_s = ca.vertcat(*symbolic.g) if symbolic.g else ca.SX(0, 1)
    g_n = ca.vertcat(*numeric.g) if numeric.g else ca.SX(0, 1)
    assert str(g_s) == str(g_n)


def test_single_entry_rows_become_the_bounds_they_state():
    A = np.array([[2.0, 0.0], [0.0, -4.0], [1.0, 1.0]])
    _, B = _both(A, np.array([1.0, 2.0, 3.0]), n_other=0)
    lbx, ubx = np.concatenate(B.lbx), np.concatenate(B.ubx)
    assert ubx[0] == 0.5 and lbx[1] == -0.5                  # 2 v0 <= 1, -4 v1 <= 2
    assert np.isneginf(lbx[0]) and np.isposinf(ubx[1])
    assert len(B.eq) == 1 and np.concatenate(B.ubg).tolist() == [3.0]   # v0 + v1 <= 3 stays a row


def test_an_all_zero_row_that_cannot_be_met_is_named():
    B = _Builder()
    v, iv = B.var("v", 2)
    with pytest.raises(ValueError, match="state constraint at stage 3 row 1 cannot be met"):
        B.upper_linear(np.array([[1.0, 0.0], [0.0, 0.0]]), v, iv, np.array([1.0, -1.0]),
                       "state constraint at stage 3")
