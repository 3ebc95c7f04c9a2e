"""benchmarks.throughput: the ceiling probe, and the pair kernel's work-item rule it was tuned with."""

import math

import pytest

from benchmarks import throughput
from psph.assemble import CHUNKS_PER_ITEM, MIN_ITEMS_PER_THREAD, work_item_chunks
from psph.physics.fluid import CHUNK


def test_work_items_are_large_but_every_thread_gets_several():
    assert work_item_chunks(100_000, 2) == CHUNKS_PER_ITEM
    for n in (1, 63, 64, 1000, 5000, 20_000, 10 ** 6):
        for threads in (1, 2, 8):
            items = work_item_chunks(n, threads)
            assert 1 <= items <= CHUNKS_PER_ITEM
            n_chunks = math.ceil(n / CHUNK)
            share = MIN_ITEMS_PER_THREAD * threads
            if items > 1:  # every thread gets its share of items...
                assert n_chunks // items >= share
            if items < CHUNKS_PER_ITEM:  # ...and items are only as small as that needs
                assert n_chunks // (items + 1) < share


def test_ceiling_rounds_are_measured_beside_the_threads(tmp_path):
    dp = throughput.dp_for("dam-break-3d", 16000, [])
    rows = throughput.measure("dam-break-3d", dp, [1, 2], steps=1, repeat=2, overrides=[], out=tmp_path,
                              ceiling=True)
    two = rows[1]
    assert len(two["all_ceilings"]) == 2 and len(two["all_speedups"]) == 2
    assert all(0.2 < c < 10 for c in two["all_ceilings"])  # twice one alone over two side by side
    assert two["efficiency"] > 0 and two["speedup_base_threads"] == 1


def test_ceiling_reports_a_worker_that_dies_instead_of_waiting_forever(tmp_path):
    with pytest.raises(throughput.WorkerDied, match="ceiling worker 0 stopped"):
        throughput.Ceiling("dam-break-3d", 1.0, [], tmp_path)  # dp = 1 m: the case refuses it in the worker


def test_particle_counts_read_as_typed():
    import argparse

    from benchmarks.throughput import particle_count

    assert particle_count("100000") == particle_count("1e5") == particle_count("100_000") == 100_000
    for bad in ("lots", "1.5", "0", "-1e5"):
        with pytest.raises(argparse.ArgumentTypeError, match="particle count"):
            particle_count(bad)
