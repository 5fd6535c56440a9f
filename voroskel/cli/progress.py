"""Progress displays of the command line: the stages of one mesh, the files of a batch.

On a terminal they are live ``rich`` displays; anywhere else (a pipe, a log file, a
test) and with ``--quiet`` nothing is shown, so logs hold only warnings, errors and the
final lines. Both are thread-safe: the inner and the outer skeleton are processed in
two threads at once and each reports its own stages.
"""

from __future__ import annotations

import threading
from typing import IO, Any


def stages(stream: IO[str], quiet: bool = False) -> StageProgress | None:
    """The progress callback of :func:`voroskel.extract` for ``stream``, or None."""
    return StageProgress(stream) if (not quiet and stream.isatty()) else None


def batch(stream: IO[str], total: int, quiet: bool = False) -> BatchProgress | None:
    """The per-mesh callback of :func:`voroskel.cli.batch.run_batch` for ``stream``, or None."""
    return BatchProgress(stream, total) if (not quiet and stream.isatty()) else None


class StageProgress:
    """One spinner line per running stage; a finished stage stays as a line with its time.

    Call it as ``progress(stage, seconds, message)``: ``seconds=None`` when a stage
    starts, its duration when it ends (:data:`voroskel.pipeline.ProgressCallback`).
    """

    def __init__(self, stream: IO[str]) -> None:
        from rich.console import Console
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        self.console = Console(file=stream, stderr=True, highlight=False)
        self.live = Progress(SpinnerColumn(), TextColumn("{task.description}"),
                             TimeElapsedColumn(), console=self.console, transient=True)
        self.tasks: dict[tuple[str, str], Any] = {}
        self.lock = threading.Lock()
        self.live.start()

    def __call__(self, stage: str, seconds: float | None, message: str) -> None:
        label = f"{stage} ({message})" if message else stage
        with self.lock:
            key = (stage, message)
            if seconds is None:
                self.tasks[key] = self.live.add_task(label, total=None)
                return
            task = self.tasks.pop(key, None)
            if task is not None:
                self.live.remove_task(task)
            self.live.console.print(f"  {stage:<16} {seconds:8.2f} s"
                                    + (f"  ({message})" if message else ""))

    def close(self) -> None:
        """End the live display (every line printed stays)."""
        self.live.stop()


class BatchProgress:
    """One bar for a batch: meshes done of all, failures, elapsed, ETA, the last file.

    Call it as ``progress(done, total, failed, elapsed, row)``
    (:data:`voroskel.cli.batch.BatchProgress`).
    """

    def __init__(self, stream: IO[str], total: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = Console(file=stream, stderr=True, highlight=False)
        self.live = Progress(TextColumn("meshes"), BarColumn(), MofNCompleteColumn(),
                             TextColumn("{task.fields[failed]} failed"),
                             TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                             TextColumn("{task.fields[last]}"), console=self.console)
        self.task = self.live.add_task("batch", total=total, failed=0, last="")
        self.live.start()

    def __call__(self, done: int, total: int, failed: int, elapsed: float,
                 row: dict[str, Any]) -> None:
        self.live.update(self.task, total=total, completed=done, failed=failed,
                         last=f"{row['file']}: {row['status']}")

    def close(self) -> None:
        """End the bar (it stays on the terminal in its final state)."""
        self.live.stop()
