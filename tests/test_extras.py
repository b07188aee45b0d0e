"""The core install works without the extras, and a feature whose extra is missing says which
one installs it (limbsim._extras)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from limbsim._extras import EXTRA_OF

#: Runs the CLI with every optional package unimportable, as in a core-only install.
_BLOCKED = textwrap.dedent(f"""
    import sys
    from importlib.abc import MetaPathFinder

    BLOCKED = {sorted(EXTRA_OF)!r}

    class Blocker(MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
            return None

    sys.meta_path.insert(0, Blocker())
    from limbsim.cli.main import main
    code = main(sys.argv[1:])
    leaked = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
    print("LEAKED", leaked)
    sys.exit(code)
""")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", _BLOCKED, *args], capture_output=True, text=True,
                          timeout=600)


def test_core_features_run_without_the_extras(tmp_path: Path) -> None:
    """run (CSV, summary, figures), export and model need no extra, and none of them imports
    one."""
    run = _cli("run", "knee-pendulum", "--out", str(tmp_path / "run"), "--set",
               "simulation.duration_s=3")
    assert run.returncode == 0, run.stderr
    assert "LEAKED []" in run.stdout
    assert (tmp_path / "run" / "knee.png").is_file()
    export = _cli("export", "knee-pendulum", "--out", str(tmp_path / "k.osim"))
    assert export.returncode == 0 and "LEAKED []" in export.stdout, export.stderr
    model = _cli("model", "arm", "--height", "1.7", "--mass", "70")
    assert model.returncode == 0 and "LEAKED []" in model.stdout


@pytest.mark.parametrize(("args", "extra"), [
    (("gui", "--port", "0"), "app"),
    (("model", "knee", "--height", "1.7", "--mass", "70", "--verify"), "symbolic"),
    (("sweep", str(Path(__file__).parent.parent / "examples" / "population.toml"), "--out", "{tmp}"),
     "sweep"),
])
def test_a_missing_extra_is_named(args: tuple[str, ...], extra: str, tmp_path: Path) -> None:
    done = _cli(*(a.replace("{tmp}", str(tmp_path / "sweep")) for a in args))
    assert done.returncode == 1, done.stdout + done.stderr
    assert f"pip install 'limbsim[{extra}]'" in done.stderr
    assert "Traceback" not in done.stderr
