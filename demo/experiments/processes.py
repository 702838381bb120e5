"""Resident memory and threads of a process and of its descendants, from Linux's /proc: the
classroom's server with the process its robots are forked from and the robots, or the soak's
own process."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class TreeStatus:
    """A process and its descendants (the students' robots, the process they are forked from)."""

    rss_mb: float  # resident memory of all of them, MiB
    threads: int  # of all of them
    processes: int
    server_rss_mb: float  # of the server process alone


def process_status(pid: int | str) -> tuple[float, int]:
    """(resident memory in MiB, threads) of process `pid` ("self": this one); (0, 0) if it has
    gone or there is no /proc."""
    rss, threads = 0.0, 0
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return rss, threads
    for line in lines:
        if line.startswith("VmRSS:"):
            rss = int(line.split()[1]) / 1024.0
        elif line.startswith("Threads:"):
            threads = int(line.split()[1])
    return rss, threads


def descendants(pid: int) -> list[int]:
    """The processes `pid` started, and theirs, and so on."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def tree_status(pid: int) -> TreeStatus:
    """`pid`'s and its descendants' memory and threads (Linux `/proc`)."""
    server_rss, threads = process_status(pid)
    rss, processes = server_rss, 1
    for child in descendants(pid):
        child_rss, child_threads = process_status(child)
        rss, threads, processes = rss + child_rss, threads + child_threads, processes + 1
    return TreeStatus(rss, threads, processes, server_rss)
