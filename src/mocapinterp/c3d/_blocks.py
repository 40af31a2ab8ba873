"""Whole-array work in blocks of frames, small enough that temporaries stay in cache.

The reader and the writer both walk the data section this way: numpy releases
the GIL inside its loops, so two threads share the blocks of a large trial.
"""

from __future__ import annotations

from collections.abc import Callable

CHUNK_SAMPLES = 1 << 16  # samples (frames x markers) per block
_MIN_BLOCKS_FOR_THREADS = 8


def frame_blocks(n_frames: int, n_markers: int) -> list[slice]:
    """Slices of frames covering ``range(n_frames)``, about CHUNK_SAMPLES samples each."""
    step = max(1, CHUNK_SAMPLES // max(n_markers, 1))
    return [slice(i, min(i + step, n_frames)) for i in range(0, n_frames, step)]


def for_each_block(n_frames: int, n_markers: int, job: Callable[[slice], None]) -> None:
    """Run ``job(block)`` on every block, on two threads when there are many."""
    blocks = frame_blocks(n_frames, n_markers)
    if len(blocks) > _MIN_BLOCKS_FOR_THREADS:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=2) as pool:
            list(pool.map(job, blocks))  # list() re-raises a job's exception
    else:
        for b in blocks:
            job(b)
