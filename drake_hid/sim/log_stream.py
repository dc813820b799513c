"""A run's logs streamed to disk as it goes, so that a long run's memory stays flat.

Drake's `VectorLogSink` keeps every sample in memory: at 1 kHz, a whole-loop run's logs take
about 1.4 MB per simulated second. `LogStream` moves them out every `period_s` of simulated
time: it appends each log's samples to an .npy file and clears the log (`VectorLog.Clear`), so
the process holds at most one period of samples. At the end `arrays` opens the files as
read-only memory maps: the same values, sample for sample, as the logs kept in memory.

Each log is two files in the directory, named by the keys of `run_scenario`'s logs: the
sample times (N,) (e.g. `state_time.npy`) and the samples (N, width) (`state.npy`), float64.
Until `close`, each file's header says it holds 0 samples; `close` writes the count in.
"""

from __future__ import annotations

import pathlib

import numpy as np

from drake_hid.errors import DrakeHidError

# Room for the header's text: the shape's digits change from 0 to the final count in place.
_HEADER_BYTES = 128


def _header(rows: int, width: int | None) -> bytes:
    """An .npy (format 1.0) header of float64 C-ordered rows, padded to _HEADER_BYTES."""
    shape = f"({rows},)" if width is None else f"({rows}, {width})"
    text = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"
    preamble = b"\x93NUMPY\x01\x00"
    length = _HEADER_BYTES - len(preamble) - 2
    return preamble + length.to_bytes(2, "little") + text.ljust(length - 1).encode() + b"\n"


class _File:
    """One array's .npy file, appended to row by row."""

    def __init__(self, path: pathlib.Path, width: int | None):
        self.path, self.width, self.rows = path, width, 0
        self.file = open(path, "wb")
        self.file.write(_header(0, width))

    def append(self, values: np.ndarray) -> None:
        # (the log's own memory, written without a copy: a log's data is a view of it)
        self.file.write(np.ascontiguousarray(values, dtype=np.float64).data)
        self.rows += values.shape[0]

    def close(self) -> None:
        self.file.seek(0)
        self.file.write(_header(self.rows, self.width))
        self.file.close()


class LogStream:
    """Streams the given loggers' samples to .npy files in `directory` (module docstring).

    Args:
        directory: Where the files go (created if missing; files of the same names are
            overwritten).
        sinks: [(time key, data key, VectorLogSink)] (`simulation.log_sinks`).
        period_s: Simulated time between two flushes [s].

    Raises:
        DrakeHidError: the directory cannot be made, or a file in it cannot be written.
    """

    def __init__(self, directory, sinks, period_s: float = 1.0):
        if not period_s > 0:
            raise DrakeHidError(f"LogStream period_s must be > 0 [s], got {period_s}")
        self.directory = pathlib.Path(directory)
        self.sinks, self.period_s = list(sinks), period_s
        self.next_flush = period_s
        self.flushes = 0
        # The most samples any log held at a flush: what the run kept in memory at most.
        self.most_held = 0
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            self.files = [(_File(self.directory / f"{time_key}.npy", None),
                           _File(self.directory / f"{data_key}.npy",
                                 logger.get_input_port().size()))
                          for time_key, data_key, logger in self.sinks]
        except OSError as error:
            raise DrakeHidError(f"log directory {str(self.directory)!r}: {error}") from None

    def due(self, root_context) -> bool:
        """Whether `period_s` has passed since the last flush."""
        return root_context.get_time() + 1e-9 >= self.next_flush

    def flush(self, root_context) -> None:
        """Appends every log's samples to its files and clears the log."""
        self.next_flush = root_context.get_time() + self.period_s
        for (_, _, logger), (times, data) in zip(self.sinks, self.files):
            log = logger.FindMutableLog(root_context)
            self.most_held = max(self.most_held, log.num_samples())
            if log.num_samples():
                try:
                    times.append(log.sample_times())
                    data.append(log.data().T)
                except OSError as error:
                    raise DrakeHidError(f"log directory {str(self.directory)!r}: writing "
                                        f"{data.path.name}: {error}") from None
                log.Clear()
        self.flushes += 1

    def close(self, root_context) -> dict:
        """The last flush; returns {key: array} (`collect_logs`' layout), each a read-only
        memory map of its file (or an empty array, which cannot be mapped)."""
        self.flush(root_context)
        arrays = {}
        for (time_key, data_key, _), files in zip(self.sinks, self.files):
            for key, file in zip((time_key, data_key), files):
                file.close()
                arrays[key] = np.load(file.path, mmap_mode="r" if file.rows else None)
        return arrays
