"""The batch report: one row per clip (status, error, time, foot metrics before and after),
written as CSV and JSON in OUTDIR, and a summary table for the terminal."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..core.motion.bvh import atomic_write_text

REPORT_CSV = "batch_report.csv"
REPORT_JSON = "batch_report.json"
OK, FAILED, SKIPPED, PLANNED, CANCELLED = "ok", "failed", "skipped", "planned", "cancelled"
#: (metric key, label) shown before and after in the CSV and the summary
METRICS = (
    ("slide_mean_cm", "slide cm/frame"),
    ("penetration_max_mm", "penetration max mm"),
    ("float_mean_mm", "float mm"),
    ("pelvis_drop_cm", "pelvis drop cm"),
)


@dataclass
class ClipResult:
    """One clip's line: ``input`` and ``output`` paths, ``status`` (ok / failed / skipped /
    planned / cancelled), the one-line ``error``, ``seconds`` on the worker, foot metrics dicts,
    and the ``notes`` a TD should read before trusting the output (a T-pose first frame,
    takes one after another in one file)."""

    input: str
    output: str
    status: str
    error: str = ""
    seconds: float = 0.0
    frames: int = 0
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)  # the clip's warnings (eqapp info's)


@dataclass
class Report:
    """Every clip's result, in input order, and the batch's wall-clock time."""

    clips: list[ClipResult]
    seconds: float = 0.0
    workers: int = 0
    repaired: bool = True  # whether the recipe's rectify was on (the feet repaired)

    def count(self, status: str) -> int:
        return sum(c.status == status for c in self.clips)

    @property
    def ok(self) -> bool:
        """True when no clip failed (skipped clips were already up to date)."""
        return self.count(FAILED) == 0

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 1

    def write(self, out_dir: Path) -> None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out_dir / REPORT_CSV, self.to_csv())
        atomic_write_text(out_dir / REPORT_JSON, self.to_json())

    def to_json(self) -> str:
        data = {
            "seconds": self.seconds,
            "workers": self.workers,
            "rectify": self.repaired,
            "counts": {s: self.count(s) for s in (OK, FAILED, SKIPPED, CANCELLED)},
            "clips": [asdict(c) for c in self.clips],
        }
        return json.dumps(data, indent=2) + "\n"

    def to_csv(self) -> str:
        names = [f"{when}_{key}" for key, _ in METRICS for when in ("before", "after")]
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        head = ["input", "output", "status", "error", "seconds", "frames", *names, "notes"]
        writer.writerow(head)
        for c in self.clips:
            values = [_cell(d.get(key)) for key, _ in METRICS for d in (c.before, c.after)]
            row = [c.input, c.output, c.status, c.error, f"{c.seconds:.3f}", c.frames]
            writer.writerow([*row, *values, "; ".join(c.notes)])
        return buf.getvalue()

    def summary(self) -> str:
        """Counts, throughput and the mean of each metric over the clips that succeeded."""
        done = [c for c in self.clips if c.status == OK]
        rate = len(done) / self.seconds if self.seconds > 0 else 0.0
        cancelled = f", {self.count(CANCELLED)} cancelled" if self.count(CANCELLED) else ""
        lines = [
            f"{self.count(OK)} ok, {self.count(FAILED)} failed, {self.count(SKIPPED)} skipped"
            f"{cancelled} in {self.seconds:.1f} s ({rate:.2f} clips/s, {self.workers} workers)"
        ]
        lines.append(f"{'mean over ok clips':<22}{'before':>12}{'after':>12}")
        for key, label in METRICS:
            before, after = _mean(done, "before", key), _mean(done, "after", key)
            lines.append(f"{label:<22}{before:>12}{after:>12}")
        if done and not self.repaired:  # the edit's slide and float, left as the edit made them
            lines.append("after: the feet not repaired (the recipe's rectify is off)")
        lines += [f"FAILED {c.input}: {c.error}" for c in self.clips if c.status == FAILED]
        noted = sum(bool(c.notes) for c in done)
        if noted:
            lines.append(f"{noted} ok clip(s) have notes (the report's notes column)")
        return "\n".join(lines)


def _cell(value) -> str:
    return "" if value is None else f"{value:.6g}"


def _mean(clips: list[ClipResult], when: str, key: str) -> str:
    values = [getattr(c, when)[key] for c in clips if key in getattr(c, when)]
    return f"{sum(values) / len(values):.3f}" if values else "-"
