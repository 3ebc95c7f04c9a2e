"""`psph bench` in a non-editable install: the benchmarks ship with psph and run outside any checkout.

psph is installed into a fresh folder from a copy of the source (so the checkout gets no build/ or egg-info),
then run with that folder as its only PYTHONPATH entry from a directory outside the checkout."""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCE_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", "*.egg-info")


def _setuptools_builds_wheels() -> bool:
    """setuptools builds wheels itself from 70.1 on; before that it needs the wheel package."""
    import setuptools

    version = tuple(int(x) for x in setuptools.__version__.split(".")[:2])
    return version >= (70, 1) or importlib.util.find_spec("wheel") is not None


def _install(src: Path, site: Path) -> None:
    if _setuptools_builds_wheels():
        cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index",
               "--disable-pip-version-check", "--target", str(site), str(src)]
    else:  # the wheel's contents without the wheel: build_py copies what the package list and package data select
        cmd = [sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
               "--build-lib", str(site)]
    proc = subprocess.run(cmd, cwd=src, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(site, outside): psph installed non-editable into site, and an empty directory outside the checkout."""
    tmp = tmp_path_factory.mktemp("bench-install")
    src, site, outside = tmp / "src", tmp / "site", tmp / "elsewhere"
    src.mkdir()
    outside.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for name in ("psph", "benchmarks"):
        shutil.copytree(ROOT / name, src / name, ignore=SOURCE_IGNORE)
    _install(src, site)
    assert not outside.resolve().is_relative_to(ROOT)
    return site, outside


def _python(args, pythonpath: Path, cwd: Path, isolated_site: bool = False):
    """sys.executable with `pythonpath` as its only PYTHONPATH entry; `isolated_site` (-S) also leaves out the
    environment's site-packages, and with them an editable install's path hooks."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env["PYTHONPATH"] = str(pythonpath)
    flags = ["-S"] if isolated_site else []
    return subprocess.run([sys.executable, *flags, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=180)


def test_installed_package_ships_the_benchmarks(installed):
    site, outside = installed
    assert (site / "benchmarks" / "__main__.py").is_file()
    assert (site / "benchmarks" / "throughput.py").is_file()
    assert not (site / "benchmarks" / "results").exists()  # recorded results stay in the source tree


def test_psph_bench_help_runs_from_an_install(installed):
    site, outside = installed
    proc = _python(["-m", "psph", "bench", "--help"], site, outside)
    assert proc.returncode == 0, proc.stderr
    assert "usage: python -m benchmarks" in proc.stdout and "--quick" in proc.stdout
    # and it ran the installed copies, not the checkout's
    probe = ("import sys\nfrom psph.cli import main\ntry:\n    main(['bench', '--help'])\nexcept SystemExit:\n"
             "    pass\nimport psph\nprint(psph.__file__)\nprint(sys.modules['benchmarks.__main__'].__file__)\n")
    proc = _python(["-c", probe], site, outside)
    assert proc.returncode == 0, proc.stderr
    psph_file, bench_file = (Path(line).resolve() for line in proc.stdout.splitlines()[-2:])
    assert psph_file.is_relative_to(site.resolve()) and bench_file.is_relative_to(site.resolve())


def test_benchmark_module_runs_from_an_install(installed):
    site, outside = installed
    proc = _python(["-m", "benchmarks.throughput", "--help"], site, outside)
    assert proc.returncode == 0, proc.stderr
    assert "--particles" in proc.stdout


def test_psph_bench_without_the_benchmarks_names_the_fix(installed, tmp_path):
    site, outside = installed
    bare = tmp_path / "site-without-benchmarks"
    shutil.copytree(site, bare, ignore=lambda d, names: ["benchmarks"] if Path(d) == site else [])
    assert (bare / "psph" / "cli.py").is_file() and not (bare / "benchmarks").exists()
    proc = _python(["-m", "psph", "bench", "--help"], bare, outside, isolated_site=True)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("psph: error: ") and "pip install" in lines[0], proc.stderr
