"""What a run's rig reported besides its samples, as lines under a command's tables: the pacing of a
`--realtime` run and a network backend's account of its link."""

from __future__ import annotations

import numpy as np

from ..results import Run

__all__ = ["link_lines", "realtime_line"]


def link_lines(run: Run) -> tuple[str, str]:
    """A network backend's account of the run (commands, readings lost or late, watchdog trips) and a warning
    when more were lost or late than ``rig.udp.warn_lost_fraction`` or the watchdog tripped; empty for a backend
    that keeps none."""
    a = run.attrs
    if "backend_udp_commands" not in a:
        return "", ""
    n, lost, late = int(a["backend_udp_commands"]), int(a["backend_udp_lost"]), int(a["backend_udp_late"])
    trips = int(a.get("backend_udp_watchdog_trips", 0))
    share = (lost + late) / n if n else 0.0
    line = (
        f"udp link: {n} commands; readings lost {lost}, late {late} ({100 * share:.3f}%); target watchdog trips {trips}"
    )
    warn = float(a.get("backend_udp_warn_lost_fraction", 0.001))
    said = []
    if share > warn:
        said.append(f"{100 * share:.3f}% of the readings were lost or late (rig.udp.warn_lost_fraction = {warn:g})")
    if trips:
        said.append(f"the target's watchdog set 0 kV {trips} time(s) during the run")
    return line, "; ".join(said)


def realtime_line(run: Run) -> str:
    """The pacing of a --realtime run over all its segments (empty for a run recorded without it)."""
    from ..rig.pacing import lateness_summary

    parts = [s["lateness_s"][1:] for s in run.segments if "lateness_s" in s]
    if not parts:
        return ""
    Ts = float(run.attrs.get("Ts", 1e-3))
    late_after = float(run.attrs.get("backend_realtime_late_after_s", Ts / 2))
    t = lateness_summary(np.concatenate(parts), Ts, late_after)
    return (
        f"real time: {t['samples']} samples, lateness p50 {t['p50_s'] * 1e6:.1f} µs, p99 {t['p99_s'] * 1e6:.1f} µs, "
        f"max {t['max_s'] * 1e3:.3f} ms; {t['late_samples']} later than {late_after * 1e3:g} ms "
        f"({100 * t['late_fraction']:.4f}%)"
    )
