"""The fuzzers' verdict on one input: a one-line InputError naming the file, or a model
that is checked against an oracle; never another exception, a hang or a crash.

A load runs in the test process under a time bound (:class:`Watchdog`): faulthandler
ends the process with every thread's traceback if a load does not return (a hang fails
the run instead of stalling it). A crash of a parser (segfault) ends the process too,
which fails the run.
"""

from __future__ import annotations

import collections
import faulthandler
import os
import tempfile
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from symosc.errors import InputError
from symosc.robot import RobotModel, load_robot

#: Seconds a single load may take (a normal one takes milliseconds).
TIME_LIMIT = 60.0
#: Longest acceptable error line (characters): one clear line, not a dump of the input.
MAX_MESSAGE = 1000
#: Outcomes of the loads of this process ("loaded", "refused"), for reporting.
OUTCOMES: collections.Counter = collections.Counter()


class Watchdog:
    """A time bound on every load, cheap enough for thousands of loads.

    faulthandler's watchdog runs in C, so it also ends a load that hangs inside
    Pinocchio or MuJoCo holding the GIL. Re-arming it costs a thread handshake, so
    :meth:`tick` (called before each load) re-arms it only when the last arming is
    :data:`REARM` s old: every load gets between TIME_LIMIT − REARM and TIME_LIMIT.
    """

    REARM = 10.0

    def __init__(self):
        self.armed_at = None

    def tick(self) -> None:
        now = time.monotonic()
        if self.armed_at is None or now - self.armed_at > self.REARM:
            faulthandler.dump_traceback_later(TIME_LIMIT, exit=True)
            self.armed_at = now

    def stop(self) -> None:
        faulthandler.cancel_dump_traceback_later()
        self.armed_at = None


WATCHDOG = Watchdog()


@contextmanager
def fuzz_folder(factory, name: str):
    """A folder for a fuzz module's files, in RAM (/dev/shm) where there is one: the
    fuzzers write a file per example. The watchdog is stopped when the module ends."""
    shm = Path("/dev/shm")
    try:
        if shm.is_dir() and os.access(shm, os.W_OK):
            with tempfile.TemporaryDirectory(prefix=f"symosc_{name}_", dir=shm) as folder:
                yield Path(folder)
        else:
            yield factory.mktemp(name)
    finally:
        WATCHDOG.stop()


def check_message(message: str, files) -> None:
    """An error a user sees: one line, not too long, naming one of ``files``."""
    assert len(message.splitlines()) == 1 and "\n" not in message, f"not one line: {message!r}"
    assert len(message) <= MAX_MESSAGE, f"{len(message)} characters: {message[:200]!r}..."
    assert any(str(f) in message for f in files), f"names none of {[str(f) for f in files]}: {message!r}"


def load_or_refuse(files, *args, **kwargs) -> tuple[RobotModel | None, str | None]:
    """``load_robot(*args, **kwargs)`` → ``(robot, None)`` or ``(None, message)`` of an
    :class:`InputError` that passed :func:`check_message`. Any other exception
    propagates (hypothesis reports and shrinks the input)."""
    WATCHDOG.tick()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # MuJoCo's compiler warnings (re-issued by symosc)
        try:
            robot = load_robot(*args, **kwargs)
        except InputError as error:
            check_message(str(error), files)
            OUTCOMES["refused"] += 1
            return None, str(error)
    OUTCOMES["loaded"] += 1
    return robot, None


def mujoco_compile(path: Path) -> mujoco.MjModel:
    """MuJoCo's own compile of an MJCF file (the oracle), its warnings dropped (MuJoCo's
    default handler would write MUJOCO_LOG.TXT into the working directory)."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: None)
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    finally:
        mujoco.set_mju_user_warning(previous)


def symmetric_M(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """pin.crba (upper triangle) made symmetric."""
    M = pin.crba(model, model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖_F / ‖b‖_F (0 when equal), scaled so that huge entries do not overflow."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(float(np.max(np.abs(b), initial=0.0)), float(np.max(np.abs(a), initial=0.0)))
    if scale == 0.0 or np.array_equal(a, b):
        return 0.0
    return float(np.linalg.norm((a - b) / scale) / np.linalg.norm(b / scale))


def assert_positive_definite(M: np.ndarray) -> None:
    assert np.all(np.isfinite(M)), "M is not finite"
    assert np.array_equal(M, M.T)
    np.linalg.cholesky(M)  # raises LinAlgError unless positive definite


def check_finite_model(robot: RobotModel) -> None:
    """Every number of the loaded model that enters the dynamics is finite, and the
    configuration vectors have the model's sizes."""
    model = robot.model
    assert np.all(np.isfinite(model.gravity.vector)) and np.all(np.isfinite(model.armature))
    for j in range(1, model.njoints):
        assert np.all(np.isfinite(model.jointPlacements[j].homogeneous)), model.names[j]
        assert np.all(np.isfinite(model.inertias[j].matrix())), model.names[j]
    for frame in model.frames:
        assert np.all(np.isfinite(frame.placement.homogeneous)), frame.name
    assert robot.q_rest.shape == robot.q_start.shape == (model.nq,)
    assert robot.posture_kp.shape == robot.posture_kd.shape == robot.effort_limits.shape == (model.nv,)
    assert all(np.all(np.isfinite(v)) for v in (robot.q_rest, robot.q_start, robot.posture_kp, robot.posture_kd))
    assert Path(robot.source).is_file() and len(robot.source_sha256) == 64


@pytest.fixture(scope="module")
def folder(request, tmp_path_factory):
    """The fuzz module's folder for its files (``symosc_<module>_*``, in RAM where there is
    one), after the module's ``prepare_folder(path)`` if it has one. Modules import it."""
    with fuzz_folder(tmp_path_factory, request.module.__name__.removeprefix("test_")) as path:
        prepare = getattr(request.module, "prepare_folder", None)
        if prepare is not None:
            prepare(path)
        yield path
