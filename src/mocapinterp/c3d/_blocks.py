"""Whole-array work in blocks of frames, small enough that temporaries stay in cache.

The reader and the writer both walk the data section this way: numpy releases
the GIL inside its loops, so two threads share the blocks of a large trial.
"""

from __future__ import annotations

from collections.abc import Callable

CHUNK_SAMPLES = 1 << 16  # samples (frames x markers) per block
_MIN_BLOCKS_FOR_THREADS = 8  # blocks of CHUNK_SAMPLES; fewer run on the calling thread


def frame_blocks(n_frames: int, n_markers: int, samples: int = CHUNK_SAMPLES) -> list[slice]:
    """Slices of frames covering ``range(n_frames)``.

    Parameters
    ----------
    n_frames, n_markers : int
        Shape of the data.
    samples : int
        About how many samples (frames x markers) each block holds; a block
        holds at least one frame.

    Returns
    -------
    list of slice
    """
    step = max(1, samples // max(n_markers, 1))
    return [slice(i, min(i + step, n_frames)) for i in range(0, n_frames, step)]


def for_each_block(n_frames: int, n_markers: int, job: Callable[[slice], None],
                   samples: int = CHUNK_SAMPLES) -> None:
    """Run ``job(block)`` on every block of frames, on two threads for large data.

    Parameters
    ----------
    n_frames, n_markers : int
        Shape of the data.
    job : callable
        Called once per block with its slice of frames; blocks never overlap,
        and may run concurrently. Its first exception is re-raised.
    samples : int
        About how many samples each block holds (see `frame_blocks`). Two
        threads are used when the data hold more than
        ``_MIN_BLOCKS_FOR_THREADS * CHUNK_SAMPLES`` samples, whatever the
        block size.
    """
    blocks = frame_blocks(n_frames, n_markers, samples)
    per_chunk = max(1, CHUNK_SAMPLES // max(samples, 1))
    if len(blocks) > _MIN_BLOCKS_FOR_THREADS * per_chunk:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=2) as pool:
            list(pool.map(job, blocks))  # list() re-raises a job's exception
    else:
        for b in blocks:
            job(b)
