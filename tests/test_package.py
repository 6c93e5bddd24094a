"""The installed package, not the checkout: a wheel built from the project, installed without
--editable into a fresh venv (which borrows this venv's dependencies), used from a folder outside
the checkout through its console scripts."""

import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("package")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                            str(root / "wheel"), str(REPO)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (root / "wheel").glob("tia_repro-*.whl")
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root / "venv")], check=True)
    python = root / "venv" / "bin" / "python"
    venv_site = subprocess.run([str(python), "-c", "import site; print(site.getsitepackages()[0])"],
                               capture_output=True, text=True, check=True).stdout.strip()
    Path(venv_site, "dependencies.pth").write_text(site.getsitepackages()[0] + "\n")  # torch & co., not the project
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
                              str(wheel)], capture_output=True, text=True)
    assert install.returncode == 0, install.stderr[-3000:]
    work = root / "work"
    work.mkdir()
    return {"wheel": wheel, "bin": root / "venv" / "bin", "work": work}


def run(installed, *command: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("TIA_CONFIG_DIR", "PYTHONPATH")}
    return subprocess.run([str(installed["bin"] / command[0]), *command[1:]], cwd=installed["work"], env=env,
                          capture_output=True, text=True, timeout=600)


def test_the_wheel_ships_every_preset_and_the_paper_reference(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    presets = {f"tia/presets/{p.relative_to(REPO / 'configs')}" for p in (REPO / "configs").rglob("*")
               if p.is_file() and p.suffix in (".yaml", ".md")}
    assert presets and presets <= names, sorted(presets - names)
    assert "pipeline/reference/paper_reference.yaml" in names
    assert not any(n.startswith(("results/", "tests/", "pipeline/reference/mini")) for n in names)


def test_console_scripts_train_branch_evaluate_and_run_the_pipeline_outside_the_checkout(installed):
    where = run(installed, "python", "-c", "import tia; print(tia.__file__)")
    assert str(REPO) not in where.stdout and "site-packages" in where.stdout
    shown = run(installed, "tia-train", "method=tia", "--cfg", "job")
    assert shown.returncode == 0 and "name: tia" in shown.stdout
    tiny = ["budget=smoke", "budget.steps=750", "model.width=0.25", "agent.eval_samples=4", "threads=1"]
    trained = run(installed, "tia-train", *tiny, "run_dir=run")
    assert trained.returncode == 0, trained.stderr[-2000:]
    stopped = run(installed, "tia-train", *tiny, "run_dir=part", "stop_at=500")
    assert stopped.returncode == 0 and "stopped at a checkpoint" in stopped.stderr, stopped.stderr[-2000:]
    branched = run(installed, "tia-branch", "run_dir=part", "out=branch", "reinit=value")
    assert branched.returncode == 0 and "value re-drawn" in branched.stderr, branched.stderr[-2000:]
    evaluated = run(installed, "tia-evaluate", "run_dir=run", "episodes=1")
    assert evaluated.returncode == 0 and "over 1 episodes" in evaluated.stdout, evaluated.stderr[-2000:]
    listed = run(installed, "tia-pipeline", "list")
    assert listed.returncode == 0 and "mini_manyworld" in listed.stdout
    smoke = run(installed, "tia-pipeline", "run", "smoke_manyworld", "--executor", "debug")
    assert smoke.returncode == 0, smoke.stderr[-3000:]
    table = (installed["work"] / "paper_figs" / "smoke_manyworld" / "table4.md").read_text()
    assert "[paper 246.0" in table  # the paper's numbers, from the packaged reference file
