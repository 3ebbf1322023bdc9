"""Stage 1 (URDF): Pinocchio's URDF parser with one-line errors, and distinct frame names.

urdfdom, which Pinocchio parses URDF files with, writes what it refuses to the process's
standard error (console_bridge), and Pinocchio raises only "does not contain a valid URDF
model". :func:`parse_urdf` captures that output: its first error line is the message.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import pinocchio as pin

from symosc.errors import InputError

_STDERR_LOCK = threading.Lock()  # the process's file descriptor 2 is redirected while parsing


def parse_urdf(path: Path, floating_base: bool, unnamed: bool = False) -> pin.Model:
    """Pinocchio's URDF parser, with the console output of urdfdom (console_bridge writes
    it to file descriptor 2) captured: its first error line, which says what is wrong,
    becomes the one-line message; its warnings become Python warnings. An error logged
    by urdfdom refuses the file even when Pinocchio builds a model (an ``<inertial>``
    without ``<inertia>`` becomes a point mass): the two parsers disagree on the file.

    ``unnamed``: the ``<robot>`` element has no ``name`` (urdfdom refuses such a file, as
    example-robot-data's ur3.urdf): it is parsed from its text with the file's stem as
    the name, nothing else changed."""
    with _STDERR_LOCK, tempfile.TemporaryFile() as captured:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        try:
            root_joint = [pin.JointModelFreeFlyer()] if floating_base else []
            if unnamed:
                model = pin.buildModelFromXML(_named(path), *root_joint)
            else:
                model = pin.buildModelFromUrdf(str(path), *root_joint)
            error = None
        except Exception as raised:  # Pinocchio raises bare RuntimeError/ValueError
            model, error = None, raised
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        lines = captured.read().decode("utf-8", "replace").splitlines()
    for line in lines:
        if line.startswith("Warning:"):
            warnings.warn(f"{path}: URDF parser: {line.removeprefix('Warning:').strip()}", stacklevel=3)
    causes = [line.removeprefix("Error:").strip() for line in lines if line.startswith("Error:")]
    if error is None and not causes:  # (urdfdom may log an error and leave an element out)
        return model
    fallback = " ".join(str(error).split()).split("message: ", 1)[-1]  # Pinocchio's, without its C++ location
    raise InputError(f"{path}: cannot be parsed: {(causes or [fallback])[0]}")


def _named(path: Path) -> str:
    """The URDF text of ``path`` with ``name="<stem>"`` added to its ``<robot>`` element."""
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.fromstring(path.read_bytes())
    root.set("name", path.stem)
    return ElementTree.tostring(root, encoding="unicode")


def distinct_frame_names(model: pin.Model) -> None:
    """A URDF joint named like a link: its frame becomes ``<name>_joint``, so that a
    frame name (a task frame) means one frame, the link's (Pinocchio's getFrameId
    refuses a name that several frames carry). After locking: Pinocchio's reduction finds
    joints by their frames."""
    names = [frame.name for frame in model.frames]
    taken = set(names)
    for i, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.BODY and names.count(frame.name) > 1:
            renamed, k = f"{frame.name}_joint", 1
            while renamed in taken:
                renamed, k = f"{frame.name}_joint{k}", k + 1
            taken.add(renamed)
            frame.name = renamed
            model.frames[i] = frame
