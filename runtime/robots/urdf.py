"""The Panda URDF shared by the generator (``codegen/franka.py``) and the Pinocchio plant (``sims/franka``).

One place says which description the generated Franka artifact was written for: the ``example-robot-data``
distribution at :data:`URDF_VERSION` (the version pinned in ``pyproject.toml``), the file
:data:`URDF_IN_DISTRIBUTION` inside it, and that file's sha256 :data:`URDF_SHA256`. The codegen manifest's
hash covers this module, not the URDF, so a different URDF must fail instead of silently changing the model.
The file is located through ``importlib.metadata`` (never a fixed path, never an import of the package).

Also the arm's naming facts both sides use: the actuated joints, the end-effector frame E and the finger
joints locked at 0.04 m each (an opening of 0.08 m, the grasped block's width).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
from pathlib import Path

from runtime.errors import RobotDescriptionError

URDF_DISTRIBUTION = "example-robot-data"
#: The distribution version whose panda.urdf hashes to :data:`URDF_SHA256` (pinned in pyproject.toml).
URDF_VERSION = "6.0.0"
URDF_IN_DISTRIBUTION = "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
#: sha256 of the URDF the generated Franka model was written for (example-robot-data 6.0.0).
URDF_SHA256 = "63792d2679f22c4e41cda2c4d9d903644e628970ad0656b9eec8485113941555"
ARM_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
EE_FRAME = "panda_hand_tcp"
#: Rigid joints held at a non-zero value [m]: the fingers, opened to the block width 0.08 m.
LOCKED_JOINTS: dict[str, float] = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}


def urdf_path() -> Path:
    """Path of ``panda.urdf`` inside the installed ``example-robot-data`` distribution (not hash-checked).

    Raises
    ------
    RobotDescriptionError
        If the distribution is not installed or lacks the file.
    """
    try:
        dist = importlib.metadata.distribution(URDF_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotDescriptionError(
            f"the Panda URDF comes from '{URDF_DISTRIBUTION}', which is not installed: "
            f"pip install '{URDF_DISTRIBUTION}=={URDF_VERSION}' (or the extras '.[codegen]' / '.[sims]')",
            distribution=URDF_DISTRIBUTION,
        ) from exc
    path = Path(str(dist.locate_file(URDF_IN_DISTRIBUTION)))
    if not path.is_file():
        raise RobotDescriptionError(
            f"{URDF_DISTRIBUTION} {dist.version} is installed but has no {URDF_IN_DISTRIBUTION}",
            path=str(path),
        )
    return path


def check_urdf(path: Path) -> bytes:
    """The URDF's bytes after checking its sha256 against :data:`URDF_SHA256`.

    Raises
    ------
    RobotDescriptionError
        If the file's sha256 differs (another example-robot-data version, or an edited file).
    """
    data = path.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    if digest != URDF_SHA256:
        raise RobotDescriptionError(
            f"{path} differs from the URDF the Franka model is written for (URDF_SHA256 {URDF_SHA256[:12]}…, "
            f"example-robot-data {URDF_VERSION}); install that version, or review the model in "
            "codegen/franka.py and update URDF_SHA256 and URDF_VERSION in runtime/robots/urdf.py",
            path=str(path), sha256=digest[:12],
        )
    return data


def pinned_urdf() -> Path:
    """Path of the installed ``panda.urdf``, checked against the pinned sha256 (for codegen and sims)."""
    path = urdf_path()
    check_urdf(path)
    return path
