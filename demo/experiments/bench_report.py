"""What a bench run reports: the machine and the library versions it ran on, the text table
`dcm-stepping bench` prints, and `bench.json` (the numbers come from `demo.experiments.bench`).
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import mujoco


def machine_info() -> dict:
    """CPU model and core count of this machine (and the Python it runs)."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        "cpu_model": cpu or platform.machine(),
        "cpu_count": os.cpu_count(),
        "cpu_count_usable": usable,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def versions() -> dict:
    import numpy
    import osqp
    import pinocchio
    import scipy

    out = {
        "mujoco": mujoco.__version__,
        "pin": pinocchio.__version__,
        "osqp": osqp.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
    }
    for optional in ("daqp", "proxsuite"):
        try:
            module = __import__(optional)
        except ImportError:
            continue
        out[optional] = str(getattr(module, "__version__", "installed"))
    return out


def _row(label: str, stats: dict[str, float | None]) -> str:
    if stats["p50"] is None:  # not measured: the levels ran in one compiled call
        return f"  {label:<22}{'-':>9}{'-':>9}{'-':>10}"
    return f"  {label:<22}{stats['p50']:>9.1f}{stats['p99']:>9.1f}{stats['max']:>10.1f}"


def format_report(report: dict) -> str:
    """The terminal table: one block per scenario (and back end), microseconds per tick."""
    m, v = report["machine"], report["versions"]
    lines = [
        f"machine: {m['cpu_model']}, {m['cpu_count']} cores; "
        + ", ".join(f"{k} {val}" for k, val in v.items()),
        f"physics alone (all scenarios): {report['physics_only_real_time_factor']:.1f}x real time",
    ]
    by_solver = report.get("by_qp_solver", {report["qp_solver"]: report["scenarios"]})
    for solver, runs in by_solver.items():
        for name, r in runs.items():
            fell = f"FELL ({r['fall_reason']})" if r["fell"] else "no fall"
            factors = r.get("real_time_factor_runs", [])
            spread = (
                f" (median of {len(factors)} runs: " + ", ".join(f"{f:.2f}" for f in factors) + ")"
                if len(factors) > 1
                else ""
            )
            lines += [
                "",
                f"{name} [robot {r['robot']}, step adjustment "
                f"{r.get('step_adjustment', 'location')}, qp solver {solver}]: "
                f"{r['simulated_s']:.2f} s "
                f"simulated, real-time factor {r['real_time_factor']:.2f}{spread} (physics alone "
                f"{r['physics_only_real_time_factor']:.1f}, loop {r['slower_than_physics']:.1f}x "
                f"slower), QP failures {r['qp_failures']}, {fell}",
                f"  {'part (us per tick)':<22}{'p50':>9}{'p99':>9}{'max':>10}  share of ticks:"
                " qp solver, exact projection; iterations p50/p99/max",
            ]
            for part, stats in r["tick_us"].items():
                row = _row(part, stats)
                if part in r["qp_iterations"]:
                    it = r["qp_iterations"][part]
                    share = 100.0 * r["qp_solver_share"][part]
                    projected = 100.0 * r["projection_share"][part]
                    row += (
                        f"  {share:5.1f} %, {projected:5.1f} %; "
                        f"{it['p50']:.0f}/{it['p99']:.0f}/{it['max']:.0f}"
                    )
                lines.append(row)
            if any(stats["p50"] is None for stats in r["tick_us"].values()):
                lines.append("  (-: the levels ran in one compiled call, timed together in qp)")
    if len(by_solver) > 1:
        lines += ["", "side by side (controller p50 / p99 / max us, real-time factor):"]
        for name in report["scenarios"]:
            cells = []
            for solver, runs in by_solver.items():
                c = runs[name]["tick_us"]["controller"]
                rtf = runs[name]["real_time_factor"]
                cells.append(
                    f"{solver}: {c['p50']:.0f} / {c['p99']:.0f} / {c['max']:.0f}, RTF {rtf:.2f}"
                )
            lines.append(f"  {name:<14}" + " | ".join(cells))
    return "\n".join(lines) + "\n"


def write_report(report: dict, out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "bench.json"
    path.write_text(json.dumps(report, indent=2) + "\n")
    return path
