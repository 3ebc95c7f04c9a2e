"""The names of what a run writes into its output folder: one place, for the writers and for --overwrite."""

CHECKPOINT = "checkpoint.h5"
LAST_GOOD = "last_good.h5"      # after a divergence: the checkpoint of the step before
PICTURES = "pictures"           # the PNGs of a fluid run (psph.io.pictures)
PROBES = "probes"               # one CSV per probe set, NAME.csv (psph.probes)
# files of a run in the output folder, and in its sub-folders (what --overwrite may remove)
RUN_FILES = ("summary.json", "timeseries.csv", "log.txt", CHECKPOINT, LAST_GOOD, "particles.pvd", "case.toml",
             "solid.pvd", "structure.pvd", "tip_displacement.png", "lift_drag.png")
RUN_FOLDER_FILES = {"snapshots": ("snap_*.h5", "snap_*.vtu", "solid_*.vtu", "structure_*.vtu"),
                    PICTURES: ("comparison.png", "particles_*.png"),
                    PROBES: ("*.csv",)}


def structure_snapshot(particles_snapshot: str) -> str:
    """The .vtu of a fluid run's deformed structure beside a particles snapshot (snapshots/snap_00003.vtu ->
    snapshots/structure_00003.vtu)."""
    head, _, tail = particles_snapshot.rpartition("snap_")
    return f"{head}structure_{tail}"
