"""What a node's process runs between ``fork`` and ``exec`` (its ``preexec_fn``) imports nothing and loads
no library: another thread of the parent may hold an import lock at the fork, and the child would wait
for it forever (pen_hand.ros.processes._libc_prctl).  A trial that imported on a thread while the nodes
were spawned hung one run in ten that way, in ``import ctypes``."""

from __future__ import annotations

import dis
import signal
import subprocess
import sys

from pen_hand.ros import processes


def _imports(fn) -> list[str]:
    return [i.argval for i in dis.get_instructions(fn) if i.opname in ("IMPORT_NAME", "IMPORT_FROM")]


def test_the_child_s_code_before_exec_imports_nothing():
    in_child = [
        processes._preexec(0),
        processes._preexec(5),
        processes.realtime_priority_setter(5),
        processes.set_pdeathsig,
        processes.default_stop_signals,
        processes.prctl,
    ]
    found = {fn.__qualname__: _imports(fn) for fn in in_child}
    assert not any(found.values()), found


def test_the_death_signal_is_set_in_the_child():
    # prctl resolved in the parent still works in the child: PR_GET_PDEATHSIG reads back SIGKILL
    code = (
        "import ctypes, sys\n"
        "v = ctypes.c_int(0)\n"
        "ctypes.CDLL('libc.so.6').prctl(2, ctypes.byref(v), 0, 0, 0)\n"  # PR_GET_PDEATHSIG
        "print(v.value)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], preexec_fn=processes._preexec(0), capture_output=True, text=True, timeout=60
    )
    assert processes._PRCTL is not None and out.stdout.strip() == str(int(signal.SIGKILL)), (out.stdout, out.stderr)
