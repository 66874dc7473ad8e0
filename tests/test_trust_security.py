"""Issue 23: trust documented; ``python -m mpcc`` keeps the current directory off the
import path unless asked; bad ``module:factory`` strings; TLS for Dask sweeps."""

import pathlib
import re
import shutil
import subprocess

import pytest
from mpcc_process import child_env, run_mpcc, run_spec, toml_text

from mpcc import _validate
from mpcc.cli import main
from mpcc.experiments.spec import RunSpec, SpecError

ROOT = pathlib.Path(__file__).resolve().parents[1]
BASE = run_spec(backend="ipopt")

EVIL = """
import pathlib
import mpcc

def factory():
    pathlib.Path({marker!r}).write_text("imported from the current directory")
    return mpcc.Bicycle()
"""

SPEC = toml_text(run_spec(model="evil_models:factory", backend="ipopt"))


def _run_in(cwd, *extra):
    return run_mpcc("run", "spec.toml", "--out", "out", "--quiet", *extra, cwd=cwd,
                    env=child_env(drop=("PYTHONPATH",)))


def test_python_m_mpcc_does_not_import_from_the_current_directory(tmp_path):
    marker = tmp_path / "IMPORTED"
    (tmp_path / "evil_models.py").write_text(EVIL.format(marker=str(marker)))
    (tmp_path / "spec.toml").write_text(SPEC)
    proc = _run_in(tmp_path)
    assert not marker.exists(), "a module of the current directory was imported"
    assert proc.returncode == 2
    assert "cannot import 'evil_models'" in proc.stderr and "--allow-cwd-imports" in proc.stderr


def test_allow_cwd_imports_puts_it_back(tmp_path):
    marker = tmp_path / "IMPORTED"
    (tmp_path / "evil_models.py").write_text(EVIL.format(marker=str(marker)))
    (tmp_path / "spec.toml").write_text(SPEC)
    proc = _run_in(tmp_path, "--allow-cwd-imports")
    assert marker.exists(), proc.stderr
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize(("model", "message"), [
    (".x:y", "relative module '.x'"),
    (":", "no module before the colon"),
    (":factory", "no module before the colon"),
    ("os:", "no valid factory name after the colon"),
    ("os.path:", "no valid factory name after the colon"),
    ("my module:f", "'my module' is not a dotted module path"),
    ("a..b:f", "'a..b' is not a dotted module path"),
])
def test_bad_factory_strings_are_clear(model, message):
    with pytest.raises(SpecError, match="fleet.model: .*" + re.escape(message)):
        RunSpec.from_dict({**BASE, "fleet": {**BASE["fleet"], "model": model}})


def test_a_dotted_factory_resolves():
    spec = RunSpec.from_dict({**BASE, "fleet": {**BASE["fleet"], "model": "mpcc:Bicycle"}})
    assert spec.build().model.nx == 4


# -- Dask ------------------------------------------------------------------------
def test_security_argument_is_checked():
    from distributed import Security

    from mpcc import sweep

    with pytest.raises(ValueError, match="'serial' makes none"):
        sweep([BASE], scheduler="serial", security=Security(), progress=False)
    with pytest.raises(ValueError, match="needs a 'tls://' scheduler"):
        sweep([BASE], scheduler="tcp://127.0.0.1:1", security=Security(), progress=False)
    with pytest.raises(ValueError, match="security=True"):
        sweep([BASE], scheduler="tls://127.0.0.1:1", security=True, progress=False)
    with pytest.raises(TypeError, match="distributed.Security"):
        sweep([BASE], security="yes", progress=False)


def test_cli_tls_flags_need_both_files(tmp_path, capsys):
    (tmp_path / "sweep.toml").write_text('[base.region]\nbox = [0, 0, 1, 1]\n[base.fleet]\n'
                                         'model = "Bicycle"\nrobots = 2\nseed = 0\n')
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(tmp_path / "sweep.toml"), "--out", str(tmp_path / "o"),
              "--tls-ca-file", str(tmp_path / "ca.pem")])
    assert exc.value.code == 2
    assert "--tls-cert" in capsys.readouterr().err


def _certificates(d):
    """A certificate authority and one certificate it signed for 127.0.0.1 (openssl)."""
    def ssl(*args):
        subprocess.run(["openssl", *args], cwd=d, check=True, capture_output=True, timeout=60)

    ssl("req", "-x509", "-nodes", "-newkey", "rsa:2048", "-days", "1", "-keyout", "ca.key",
        "-out", "ca.pem", "-subj", "/CN=mpcc test CA")
    ssl("req", "-nodes", "-newkey", "rsa:2048", "-keyout", "key.pem", "-out", "req.pem",
        "-subj", "/CN=127.0.0.1")
    (d / "san.cnf").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    ssl("x509", "-req", "-in", "req.pem", "-CA", "ca.pem", "-CAkey", "ca.key",
        "-CAcreateserial", "-days", "1", "-out", "cert.pem", "-extfile", "san.cnf")
    return d / "ca.pem", d / "cert.pem", d / "key.pem"


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_sweep_over_tls(tmp_path):
    from mpcc import sweep
    from mpcc.experiments.sweep import tls_security

    security = tls_security(*_certificates(tmp_path))
    result = sweep([BASE], security=security, n_workers=1, progress=False, out=tmp_path / "o")
    assert list(result.table["status"]) == ["done"]
    assert result.result(0).iterations == 1


# -- the page ----------------------------------------------------------------------
def test_security_page_lists_every_documented_maximum():
    page = (ROOT / "docs" / "security.md").read_text()
    for name, value in _validate.LIMITS.items():
        assert f"| {value} " in page, (name, value)
    from mpcc.fleet.io import MAX_LOAD_BYTES

    assert f"| {MAX_LOAD_BYTES} " in page
    for topic in ("module:factory", "notebooks", "Dask", "127.0.0.1", "distributed.Security",
                  "--allow-cwd-imports", "--checkpoint-every"):
        assert topic in page, topic
    assert "security" in (ROOT / "docs" / "index.md").read_text()
