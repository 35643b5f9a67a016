"""Parallel runs never share a domain (issue 11, item 3): the ROS_DOMAIN_ID is reserved atomically
(an exclusive flock per id, held for the run's life, plus the port check)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from pen_hand.ros import domain

N_RACERS = 8

#: a child: say it is ready, wait for the go file, reserve (every child derives the same first candidate
#: from one fake pid), print the id, hold it until the release file appears
CHILD = textwrap.dedent(
    """
    import os, sys, time
    from pen_hand.ros import domain
    go, release = sys.argv[1], sys.argv[2]
    os.getpid = lambda: 4242  # all racers start from the same candidate: only the lock can tell them apart
    print("ready", flush=True)
    while not os.path.exists(go):
        time.sleep(0.001)
    r = domain.reserve_domain_id()
    print(r.domain, time.monotonic(), flush=True)
    while not os.path.exists(release):
        time.sleep(0.01)
    r.release()
    """
)


def test_eight_racing_reservations_get_eight_different_ids(tmp_path, monkeypatch):
    monkeypatch.delenv(domain.FORCE_ENV, raising=False)
    env = {k: v for k, v in os.environ.items() if k != domain.FORCE_ENV}
    go, release = tmp_path / "go", tmp_path / "release"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", CHILD, str(go), str(release)], stdout=subprocess.PIPE, text=True, env=env
        )
        for _ in range(N_RACERS)
    ]
    try:
        for p in procs:  # every child imported and waiting: they race at once
            assert p.stdout.readline() == "ready\n", "a racer died before it was ready"
        go.touch()
        lines = []
        for p in procs:
            line = p.stdout.readline()  # blocks until that child has reserved
            assert line, "a racer died before reserving"
            lines.append(line.split())
        release.touch()
        for p in procs:
            assert p.wait(timeout=120) == 0
    finally:
        release.touch()
        for p in procs:
            if p.poll() is None:
                p.kill()
    ids = [int(d) for d, _ in lines]
    stamps = [float(t) for _, t in lines]
    assert len(set(ids)) == N_RACERS, ids
    assert all(1 <= d <= 100 for d in ids)
    print(f"reserved {sorted(ids)} within {1e3 * (max(stamps) - min(stamps)):.1f} ms")


def test_a_reservation_is_exclusive_until_released(monkeypatch):
    monkeypatch.delenv(domain.FORCE_ENV, raising=False)
    monkeypatch.setattr(domain.os, "getpid", lambda: 5000 + 60)
    with domain.reserve_domain_id() as first:
        assert first.locked
        second = domain.reserve_domain_id()  # same first candidate: the lock sends it on
        assert second.domain != first.domain
        second.release()
    fd = domain._try_lock(first.domain)  # released: its lock is free again
    if fd is None:
        pytest.skip(f"a parallel run took domain {first.domain} the instant it was released")
    os.close(fd)


def test_a_dead_holder_frees_its_domain(monkeypatch):
    """The kernel drops a flock when its holder dies, even by SIGKILL: no stale lock files to clean."""
    monkeypatch.delenv(domain.FORCE_ENV, raising=False)
    child = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import os, sys, time\nfrom pen_hand.ros import domain\nos.getpid = lambda: 6070\n"
            "print(domain.reserve_domain_id().domain, flush=True)\ntime.sleep(600)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        held = int(child.stdout.readline())
        monkeypatch.setattr(domain.os, "getpid", lambda: 6070)
        with domain.reserve_domain_id() as other:
            assert other.domain != held
    finally:
        child.kill()
        child.wait()
    fd = domain._try_lock(held)  # the kernel dropped the dead holder's lock: no stale lock file to clean
    if fd is None:
        pytest.skip(f"a parallel run took domain {held} the instant its holder died")
    os.close(fd)
