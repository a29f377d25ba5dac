"""Before a detecting run: is a mode's first visit shorter than ``[detection] learn_time``? Then say so.

A mode the detector has not learnt (used for less than ``learn_time``, and no stack rows from a saved bank) is left
only by the index rule and no new payload is judged while it is in use, so a schedule of visits shorter than
``learn_time`` finds switches late or never. Measured on our own 5-joint arm (benchmarks/detection_own_arm/arm5.toml,
``mode_bank``, concurrent learning) with 1.2 s visits: at ``learn_time`` 2 s the part was first found after 1.0 s and
visits later ran at up to 1.5 rad RMS; at 0.8 s every switch after the first visits took 1-2 ms and the worst visit
was 0.2 rad, the first of the tool (docs: howto/detect-modes.md).
"""

from __future__ import annotations

from collections.abc import Sequence

from piecewise_adaptive.modes import Segment


def short_first_visit(law: object, segments: Sequence[Segment]) -> str | None:
    """The warning naming every mode ``law``'s detector has not learnt whose first visit ends before ``learn_time``
    [s] (the run's last segment, cut by its end, apart), or None (no detector, or none that short)."""
    detector = getattr(law, "detector", None)
    bank = getattr(law, "bank", None)
    if detector is None or bank is None:
        return None
    learn_time = float(detector.settings.learn_time)
    learnt = dict(zip(bank.mode_names, bank.learnt(), strict=True))
    seen: set[str] = set()
    short: list[Segment] = []
    for segment in segments[:-1]:
        if segment.mode in seen:
            continue
        seen.add(segment.mode)
        if learnt.get(segment.mode, False):
            continue  # learnt before: a candidate from the first step
        if segment.end - segment.start < learn_time:
            short.append(segment)
    if not short:
        return None
    visits = ", ".join(f"{s.mode!r} {s.end - s.start:.3g} s (from t = {s.start:.6g} s)" for s in short)
    shortest = min(s.end - s.start for s in short)
    return (f"detection: the first visits of {visits} last less than [detection] learn_time = {learn_time:.3g} s: "
            "until a mode has been used that long it is left only by the index rule and no new payload is judged, so "
            "switches will be found late or not at all "
            f"(set learn_time below your visits, e.g. {0.6 * shortest:.2g} s)")
