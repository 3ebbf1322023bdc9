"""Fork server of the CLI fuzz test: runs ``symosc`` command lines in child processes.

A fresh interpreter imports symosc once; each request (one JSON line on stdin:
``{"argv": [...], "timeout": s}``) runs in a forked child exactly as the ``symosc``
console script runs (``sys.exit(main())``; an uncaught exception is printed by
``sys.excepthook``, the interpreter's traceback, and exits 1), with stdin on /dev/null and
stdout and stderr in files. The reply (one JSON line on stdout) holds the exit code
(negative: the signal that ended the child, None: killed after the timeout), stdout and
stderr. A crash or a hang of one command line thus ends only its child.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
import time

import symosc.api  # noqa: F401  (imported once here, not in every child)
import symosc.codegen.render  # noqa: F401
import symosc.controllers  # noqa: F401
from symosc.cli import main


def _child(argv: list[str], out: str, err: str) -> None:
    """The command line in this (forked) process; never returns."""
    code = 70
    try:
        os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
        os.dup2(os.open(out, os.O_WRONLY | os.O_CREAT, 0o600), 1)
        os.dup2(os.open(err, os.O_WRONLY | os.O_CREAT, 0o600), 2)
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse: usage errors (2), --help (0)
            code = exit_.code if isinstance(exit_.code, int) else 1
        except BaseException:  # what the interpreter prints for an uncaught exception
            sys.excepthook(*sys.exc_info())
            code = 1
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)


def run(argv: list[str], timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out, err = os.path.join(folder, "stdout"), os.path.join(folder, "stderr")
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(argv, out, err)
        deadline = time.monotonic() + timeout
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                code = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                code = None
                break
            time.sleep(0.002)
        texts = []
        for path in (out, err):
            with open(path, "rb") if os.path.exists(path) else open(os.devnull, "rb") as f:
                texts.append(f.read().decode("utf-8", "replace"))
    return {"code": code, "stdout": texts[0], "stderr": texts[1]}


if __name__ == "__main__":
    for line in sys.stdin:
        request = json.loads(line)
        print(json.dumps(run(request["argv"], request["timeout"])), flush=True)
