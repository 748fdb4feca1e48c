"""Contact intervals edited by hand (the window's contact editor), and the foot metrics it
shows live. Every edit returns new Contacts; the session keeps them in ``rectify.contacts``."""

from __future__ import annotations

from ..feet.contacts import Contacts

#: A new interval's length, in frames, when the user adds one with a click.
NEW_INTERVAL_SECONDS = 0.25


def interval_at(contacts: Contacts, foot: str, frame: int) -> tuple[int, int] | None:
    """The interval of ``foot`` that covers ``frame``, or None."""
    return next(((s, e) for s, e in contacts.intervals(foot) if s <= frame <= e), None)


def moved_end(contacts: Contacts, foot: str, interval: tuple[int, int], side: str, frame: int):
    """(contacts, interval): ``interval``'s start or end (``side``) moved to ``frame``, kept
    at least one frame long and clear of its neighbours."""
    start, end = interval
    others = [iv for iv in contacts.intervals(foot) if iv != tuple(interval)]
    before = max((e for s, e in others if e < start), default=-1)
    after = min((s for s, e in others if s > end), default=contacts.n_frames)
    if side == "start":
        start = int(min(max(frame, before + 2), end))
    else:
        end = int(max(min(frame, after - 2), start))
    edited = contacts.remove(foot, interval[0]).add(foot, start, end)
    return edited, (start, end)


def added(contacts: Contacts, foot: str, frame: int, fps: float) -> Contacts:
    """A short interval of ``foot`` around ``frame`` (joined to any it touches)."""
    half = max(1, round(NEW_INTERVAL_SECONDS * fps / 2))
    last = contacts.n_frames - 1
    return contacts.add(foot, max(0, frame - half), min(last, frame + half))


def deleted(contacts: Contacts, foot: str, frame: int) -> Contacts:
    return contacts.remove(foot, frame)


def live_metrics(motion, reference, contacts) -> dict[str, float]:
    """What the contact editor shows of the result: slide (cm/frame, mean), penetration
    (mm, max), float (mm, mean), pelvis drop (cm, the root height's mean change)."""
    from ..feet.metrics import foot_metrics

    m = foot_metrics(motion, reference=reference, contacts=contacts)
    return {
        "slide": m["slide_mean_cm"],
        "penetration": m["penetration_max_mm"],
        "float": m["float_mean_mm"],
        "pelvis_drop": m.get("root_height_change_cm", 0.0),
    }


def detected(motion, units=None) -> Contacts | None:
    """The contacts found on ``motion`` (the repaired result, to show beside the ones held),
    or None for a skeleton without recognisable feet."""
    from ..feet.contacts import detect_contacts

    try:
        return detect_contacts(motion, units=units)
    except ValueError:
        return None
