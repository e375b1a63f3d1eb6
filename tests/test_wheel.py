"""The package as a user installs it: a wheel built from the checkout, installed into a fresh
virtual environment, its commands run from a folder that is not the repository.

The environment sees this interpreter's site-packages for the dependencies (a ``.pth`` line,
which adds the folder without running its ``.pth`` files, so the checkout's editable install
stays out), and ``bimanual`` itself only from the wheel. The wheel's commands here are those
that compile nothing: numba's cache is keyed by each source file's path and time stamp, so
the installed copy would compile every kernel again (4-8 minutes of CPU, beyond what CI can
give a test). What the wheel adds to the checkout is its data: the packaged scenarios (read
by ``scenario list`` and ``show``, through a packaged file that extends another) and the
page's files (served by ``view``). The commands that compile run from a temporary folder on
the checkout's install, whose kernels are cached: ``simulate`` and ``teleop`` here,
``reproduce --quick`` in ``tests/experiments/test_reproduce.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _wheel(tmp: Path) -> Path:
    """Build the wheel from a copy of the checkout (links followed), so no build files land
    in the repository."""
    tree = tmp / "tree"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    shutil.copytree(ROOT / "src", tree / "src", symlinks=False, ignore=ignore)
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, tree / name)
    pip = [sys.executable, "-m", "pip"]
    flags = ["--no-deps", "--no-build-isolation", "--no-cache-dir", "-q"]
    subprocess.run([*pip, "wheel", *flags, "-w", str(tmp / "dist"), str(tree)], check=True)
    (wheel,) = (tmp / "dist").glob("bimanual-*.whl")
    return wheel


def _venv(tmp: Path, wheel: Path) -> Path:
    """A virtual environment with the wheel installed; its ``bin`` folder."""
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = ["install", "--no-deps", "--no-index", "--no-compile", "-q", str(wheel)]
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), *install], check=True)
    return venv / "bin"


def _interruptible() -> None:
    """In the child: SIGINT as a terminal's Ctrl-C delivers it (a suite started in the
    background inherits it ignored, and Python then raises no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _served(argv: list[str], cwd: Path, env: dict[str, str]) -> str:
    """Start a serving command, fetch the page it prints, stop it with SIGINT; its output."""
    with subprocess.Popen(
        argv,
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=_interruptible,
    ) as proc:
        assert proc.stdout is not None
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if " open http" in line:
                break
        url = line.split(" open ", 1)[1].split()[0]
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=60)
        assert proc.returncode in (0, 130), "".join(lines) + rest
        return "".join(lines) + rest


def test_the_installed_wheel_runs_from_any_folder(tmp_path: Path) -> None:
    wheel = _wheel(tmp_path)
    bindir = _venv(tmp_path, wheel)
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def run(*args: str) -> str:
        done = subprocess.run(
            [str(bindir / "bimanual"), *args], cwd=work, env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, f"bimanual {' '.join(args)}:\n{done.stdout}{done.stderr}"
        return done.stdout

    where = subprocess.run(
        [str(bindir / "python"), "-c", "import bimanual; print(bimanual.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert Path(where).is_relative_to(bindir.parent)  # the wheel's copy, not the checkout
    listed = run("scenario", "list")
    assert [line.split()[0] for line in listed.splitlines()] == [
        "icub-realistic",
        "paper-calibrated",
        "paper",
    ]
    run("scenario", "show", "paper-calibrated")  # a packaged file extending another
    # The commands that compile, on the checkout's install (its cached kernels), from here:
    checkout = [sys.executable, "-c", "from bimanual.cli import main; raise SystemExit(main())"]
    done = subprocess.run(
        [*checkout, "simulate", "--set", "time.duration_s=1", "--out", "sim"],
        cwd=work,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((work / "sim" / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["controller"] == "fuzzy-pd-ff"
    viewer = [str(bindir / "bimanual"), "view", "sim", "--port", "0", "--no-meshes"]
    assert "1 run(s)" in _served(viewer, work, env)  # the wheel's page files
    teleop = [*checkout, "teleop", "--port", "0", "--no-meshes"]
    assert "device: browser" in _served(teleop, work, dict(os.environ))
