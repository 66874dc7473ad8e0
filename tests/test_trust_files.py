"""Issue 23: result files are data; their sizes are checked before they are read.

A crafted result naming ``subprocess:getoutput`` in its stored spec must run
nothing when loaded or plotted; a 200-byte ``.npz`` claiming 10**10 floats is a
``ValueError``, not a ``MemoryError``.
"""

import io
import json
import zipfile

import numpy as np
import pytest
from mpcc_process import run_mpcc
from test_fleet_result import make_result

import mpcc
from mpcc import FleetResult
from mpcc.experiments.spec import RunSpec, SpecError
from mpcc.fleet import io as fio


def _crafted(tmp_path, marker):
    """A valid result whose metadata spec names a shell command as the model factory."""
    result = make_result()
    result.metadata["spec"] = {
        "region": {"box": [0, 0, 1, 1]},
        "density": {"kind": "gaussian_mixture", "means": [[0.5, 0.5]],
                    "covariances": [[[0.02, 0], [0, 0.02]]]},
        "fleet": {"model": "subprocess:getoutput",
                  "model_options": {"cmd": f"touch {marker}"}, "robots": 2, "seed": 0},
        "run": {"iterations": 3},
    }
    path = tmp_path / "crafted.npz"
    result.save(path)
    return path


def test_plot_of_a_crafted_file_runs_nothing(tmp_path):
    marker = tmp_path / "PWNED"
    path = _crafted(tmp_path, marker)
    FleetResult.load(path)
    proc = run_mpcc("plot", path, "--out", tmp_path / "figs", timeout=120)
    assert not marker.exists(), "plot ran the command named in the file"
    assert proc.returncode == 0, proc.stderr
    for name in ("fig1.png", "fig2.png", "fig3.png"):
        assert (tmp_path / "figs" / name).stat().st_size > 0


def test_plot_draws_the_density_from_plain_data(tmp_path):
    marker = tmp_path / "PWNED"
    result = FleetResult.load(_crafted(tmp_path, marker))
    phi = fio.density_from_metadata(result.metadata)
    assert isinstance(phi, mpcc.GaussianMixture)
    np.testing.assert_array_equal(phi.means, [[0.5, 0.5]])
    assert not marker.exists()


def test_rebuilding_a_files_spec_refuses_module_factory_unless_trusted(tmp_path):
    marker = tmp_path / "PWNED"
    result = FleetResult.load(_crafted(tmp_path, marker))
    with pytest.raises(SpecError, match="fleet.model.*trusted"):
        RunSpec.from_result(result)
    assert not marker.exists()
    spec = RunSpec.from_result(result, trusted=True)  # explicit: the caller vouches for the file
    assert spec.fleet["model"] == "subprocess:getoutput"
    assert not marker.exists()  # validating it still calls nothing


def test_rebuilding_a_shipped_model_spec_needs_no_trust():
    result = make_result()
    result.metadata["spec"] = {"region": {"box": [0, 0, 1, 1]},
                               "fleet": {"model": "Bicycle", "robots": 2, "seed": 0}}
    assert RunSpec.from_result(result).fleet["model"] == "Bicycle"
    with pytest.raises(ValueError, match="no run spec"):
        RunSpec.from_result(make_result())


def test_simulated_result_stores_plot_data_as_plain_numbers(tmp_path):
    phi = mpcc.GaussianMixture([[0.3, 0.3]], [[[0.02, 0], [0, 0.02]]])
    region = mpcc.ConvexPolygon.box(0, 0, 1, 1)
    model = mpcc.Bicycle()
    x0 = np.array([[0.2, 0.2, 0, 0], [0.8, 0.7, 0, 0]])
    res = mpcc.simulate_mpcc(model, x0, region, density=phi, iterations=1, horizon=5,
                             backend="ipopt", progress=False)
    md = json.loads(json.dumps(res.metadata))   # JSON-plain
    again = fio.density_from_metadata(md)
    q = np.array([[0.3, 0.3], [0.9, 0.1]])
    np.testing.assert_allclose(again(q), phi(q), rtol=1e-14)
    assert len(md["input_bounds"]) == 2
    A_u, b_u = (np.asarray(a) for a in md["input_bounds"][0])
    assert A_u.shape[0] == b_u.shape[0]


# -- sizes ---------------------------------------------------------------------
def _npz_claiming(path, shape, dtype="<f8"):
    header = {"descr": dtype, "fortran_order": False, "shape": shape}
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    buf.write(b"\0" * 16)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("states.npy", buf.getvalue())
    return path


def test_load_refuses_a_header_claiming_more_than_the_file_holds(tmp_path):
    path = _npz_claiming(tmp_path / "bomb.npz", (10**10,))
    assert path.stat().st_size < 400
    with pytest.raises(ValueError, match=r"states.*claims shape \(10000000000,\)"):
        FleetResult.load(path)


def test_load_refuses_more_than_max_bytes(tmp_path):
    path = tmp_path / "r.npz"
    make_result().save(path)
    with pytest.raises(ValueError, match="max_bytes"):
        FleetResult.load(path, max_bytes=1000)
    assert FleetResult.load(path) == FleetResult.load(path, max_bytes=10**6)


def test_load_refuses_object_arrays(tmp_path):
    path = _npz_claiming(tmp_path / "obj.npz", (1,), dtype="|O")
    with pytest.raises(ValueError, match="Python objects"):
        fio.check_npz_sizes(path)


def test_load_of_a_directory_or_a_missing_file(tmp_path):
    with pytest.raises(ValueError, match="not a readable FleetResult"):
        FleetResult.load(tmp_path)
    with pytest.raises(FileNotFoundError):
        FleetResult.load(tmp_path / "missing.npz")
