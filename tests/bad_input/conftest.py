"""Shared by the bad-input tests: a real checkpoint to garble or to restart from."""

from pathlib import Path

import pytest

from test_bad_input import psph


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """hydrostatic-2d after 2 steps."""
    out = tmp_path_factory.mktemp("ckpt") / "out"
    r = psph("hydrostatic-2d", "--steps", 2, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out / "checkpoint.h5"
