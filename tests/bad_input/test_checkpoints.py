"""Checkpoints garbled in every way we could think of are refused at load: exit 2, one line naming the dataset or
attribute and what is wrong with it, and the earlier output in --out kept. A sound checkpoint still restarts,
also one written before checkpoints named their ids `id` (they wrote `gid`)."""

import shutil

import h5py
import numpy as np
import pytest

from test_bad_input import assert_bad_input, contents, earlier_output, psph


def _replace(f, name, value):
    del f[name]
    f[name] = value


def _edit_field(name, change):
    def edit(f):
        _replace(f["state"], name, change(f["state"][name][()]))
    return edit


def _set_attr(name, value):
    def edit(f):
        f.attrs[name] = value
    return edit


def _nan_at(row):
    def change(a):
        a = a.astype(float)
        a.flat[row] = np.nan
        return a
    return change


def _duplicate_id(ids):
    ids = ids.copy()
    ids[5] = ids[4]
    return ids


def _nested_group(f):
    f["state"].create_group("extra")


# id: (edit of the h5py file, fragments of the error line)
GARBLED = {
    "dataset-missing": (lambda f: f["state"].__delitem__("rho"), ["dataset 'rho' is missing"]),
    "ids-missing": (lambda f: f["state"].__delitem__("id"), ["dataset 'id' is missing"]),
    "attribute-missing": (lambda f: f.attrs.__delitem__("step"), ["attribute 'step' is missing"]),
    "counter-missing": (lambda f: f.attrs.__delitem__("next_output"), ["attribute 'next_output' is missing"]),
    "step-as-text": (_set_attr("step", "three"), ["attribute 'step'", "not a step count"]),
    "step-fractional": (_set_attr("step", 2.5), ["attribute 'step'", "2.5"]),
    "negative-time": (_set_attr("time", -1.0), ["attribute 'time'", "-1.0", "finite time >= 0"]),
    "nan-time": (_set_attr("time", np.nan), ["attribute 'time'"]),
    "dim-four": (_set_attr("dim", 4), ["attribute 'dim'", "2 or 3"]),
    "pvd-not-json": (_set_attr("pvd", "[[0.0, 'snap"), ["attribute 'pvd'", "JSON list"]),
    "pvd-not-a-list": (_set_attr("pvd", '{"a": 1}'), ["attribute 'pvd'", "JSON list"]),
    "pvd-pairs-wrong": (_set_attr("pvd", "[[0.0]]"), ["attribute 'pvd'"]),
    "case-toml-missing": (lambda f: f.attrs.__delitem__("case_toml"), ["not a psph checkpoint"]),
    "nan-position": (_edit_field("pos", _nan_at(7)), ["dataset 'pos'", "NaN or infinite", "row 3"]),
    "infinite-velocity": (_edit_field("vel", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 9, np.inf, a)),
                          ["dataset 'vel'", "NaN or infinite"]),
    "nan-density": (_edit_field("rho", _nan_at(0)), ["dataset 'rho'", "NaN or infinite", "row 0"]),
    "duplicated-ids": (_edit_field("id", _duplicate_id), ["appears more than once"]),
    "unknown-kind": (_edit_field("kind", lambda a: np.where(np.arange(len(a)) == 3, 7, a).astype(a.dtype)),
                     ["has kind 7", "0 (fluid), 1 (wall)"]),
    "three-columns-in-2d": (_edit_field("pos", lambda a: np.column_stack([a, a[:, :1]])),
                            ["dataset 'pos'", "columns", "2D"]),
    "short-dataset": (_edit_field("rho", lambda a: a[:-1]), ["dataset 'rho'", "rows"]),
    "text-dataset": (_edit_field("mass", lambda a: np.array([b"x"] * len(a))), ["dataset 'mass'", "not numbers"]),
    "negative-mass": (_edit_field("mass", lambda a: -a), ["not positive"]),
    "other-ids": (_edit_field("id", lambda a: a + 1000), ["other ids", "restart with the case"]),
    "column-for-a-scalar": (_edit_field("rho", lambda a: np.column_stack([a, a])), ["dataset 'rho'", "columns"]),
    "group-in-state": (_nested_group, ["something other than datasets"]),
}


@pytest.mark.parametrize("name", GARBLED)
def test_garbled_checkpoint_is_refused_at_load(tmp_path, checkpoint, name):
    edit, fragments = GARBLED[name]
    bad = tmp_path / f"{name}.h5"
    shutil.copy(checkpoint, bad)
    with h5py.File(bad, "r+") as f:
        edit(f)
    out = tmp_path / "out"
    before = earlier_output(out)
    r = psph("hydrostatic-2d", "--restart", bad, "--out", out, "--steps", 4, "--quiet", "--overwrite")
    assert_bad_input(r, str(bad), *fragments)
    assert contents(out) == before


def test_a_directory_is_not_a_checkpoint(tmp_path):
    assert_bad_input(psph("hydrostatic-2d", "--restart", tmp_path, "--out", tmp_path / "out", "--quiet"),
                     str(tmp_path))


def test_checkpoint_lacking_a_field_the_case_needs(tmp_path, checkpoint):
    """A checkpoint of the symplectic run has no Verlet history: the Verlet case cannot continue it bit for bit."""
    r = psph("hydrostatic-2d", "--restart", checkpoint, "--out", tmp_path / "out", "--steps", 4, "--quiet",
             "--set", "numerics.integrator=verlet")
    assert_bad_input(r, "no dataset 'vel_prev'", "the case (and --set) the checkpoint was written with")


def test_checkpoint_of_earlier_versions_still_restarts(tmp_path, checkpoint):
    """Checkpoints before 0.1.1 named the ids `gid`: read them as they are."""
    old = tmp_path / "old.h5"
    shutil.copy(checkpoint, old)
    with h5py.File(old, "r+") as f:
        f["state"].move("id", "gid")
    out = tmp_path / "out"
    r = psph("hydrostatic-2d", "--restart", old, "--out", out, "--steps", 4, "--quiet")
    assert r.returncode == 0, r.stderr
    with h5py.File(out / "checkpoint.h5") as f:
        assert f.attrs["step"] == 4 and "id" in f["state"] and "gid" not in f["state"]


def test_particles_on_one_place_are_refused(tmp_path, checkpoint):
    bad = tmp_path / "stacked.h5"
    shutil.copy(checkpoint, bad)
    with h5py.File(bad, "r+") as f:
        _replace(f["state"], "pos", np.zeros_like(f["state"]["pos"][()]))
    assert_bad_input(psph("hydrostatic-2d", "--restart", bad, "--out", tmp_path / "out", "--steps", 4, "--quiet"),
                     "shares its position with another")
