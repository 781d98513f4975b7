"""Checks that MuJoCo can render, made before a renderer or a viewer is created.

MuJoCo fixes its OpenGL backend from ``MUJOCO_GL`` when it is first imported: ``egl`` or
``osmesa`` render off-screen; unset (or ``glfw``) it needs a display. Without one, creating a
``mujoco.Renderer`` ends in a long ``mujoco.FatalError`` and the passive viewer exits the process
from C; these checks raise a Python exception that says what to set instead.
"""

from __future__ import annotations

import os
import sys

HEADLESS_BACKEND = "egl"
"""The backend :func:`default_to_headless` picks (``osmesa`` works too, through Mesa)."""


class RenderingUnavailableError(RuntimeError):
    """This process cannot render in the requested mode; the message says what to set."""


def has_display() -> bool:
    """Whether a window can open: an X11 or Wayland display on Linux; always on macOS, Windows."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def default_to_headless() -> None:
    """Set ``MUJOCO_GL=egl`` when it is unset and there is no display (call before importing
    mujoco; the command-line jobs do, so that they render headless)."""
    if "MUJOCO_GL" not in os.environ and not has_display():
        os.environ["MUJOCO_GL"] = HEADLESS_BACKEND


def check_offscreen_rendering() -> None:
    """Raise :class:`RenderingUnavailableError` if ``render_mode="rgb_array"`` cannot work: the
    backend MuJoCo chose at import needs a display and there is none."""
    import mujoco

    backend = getattr(getattr(mujoco, "GLContext", None), "__module__", "")
    if not backend.endswith("glfw") or has_display():
        return
    if os.environ.get("MUJOCO_GL", "").strip().lower() not in ("", "glfw"):
        hint = (
            f"MUJOCO_GL={os.environ['MUJOCO_GL']} was set after mujoco was imported; set it "
            "before the first `import mujoco` (in the shell, or at the top of the script)"
        )
    else:
        hint = "set MUJOCO_GL=egl or osmesa before mujoco is imported (e.g. export MUJOCO_GL=egl)"
    raise RenderingUnavailableError(
        'render_mode="rgb_array" needs an OpenGL backend, and MuJoCo chose GLFW with no display '
        f"($DISPLAY and $WAYLAND_DISPLAY are unset): {hint}"
    )


def check_window_rendering() -> None:
    """Raise :class:`RenderingUnavailableError` if ``render_mode="human"`` cannot open a window."""
    if not has_display():
        raise RenderingUnavailableError(
            'render_mode="human" opens a window, and there is no display ($DISPLAY and '
            '$WAYLAND_DISPLAY are unset): run it where a display is, or use render_mode="rgb_array"'
            " with MUJOCO_GL=egl or osmesa"
        )


def check_rendering(render_mode: str | None) -> None:
    """The check of ``render_mode`` ("rgb_array", "human"; None needs none), for an env's init."""
    if render_mode == "rgb_array":
        check_offscreen_rendering()
    elif render_mode == "human":
        check_window_rendering()
