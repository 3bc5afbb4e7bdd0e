"""The optional ``mujoco`` dependency, imported only when a function needs it."""

from __future__ import annotations

from types import ModuleType

from spatial_pendulum.errors import MissingDependency

INSTALL_HINT = "pip install 'spatial-pendulum[mujoco]'"
__all__ = ["INSTALL_HINT", "MissingDependency", "import_mujoco"]


def import_mujoco() -> ModuleType:
    """``import mujoco``, or :class:`MissingDependency` naming the extra to install."""
    try:
        import mujoco
    except ImportError as exc:
        raise MissingDependency(
            f"the MuJoCo validation needs the optional package 'mujoco' ({exc}); "
            f"install it with: {INSTALL_HINT}"
        ) from exc
    return mujoco
