"""The names of what a run writes into its output folder: one place, for the writers and for --overwrite."""

CHECKPOINT = "checkpoint.h5"
LAST_GOOD = "last_good.h5"      # after a divergence: the checkpoint of the step before
# files of a run in the output folder, and in its snapshots/ folder (what --overwrite may remove)
RUN_FILES = ("summary.json", "timeseries.csv", "log.txt", CHECKPOINT, LAST_GOOD, "particles.pvd", "case.toml",
             "solid.pvd", "tip_displacement.png")
SNAPSHOT_FILES = ("snap_*.h5", "snap_*.vtu", "solid_*.vtu")
