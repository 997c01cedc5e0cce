"""Tk window playback: the frame in a label, a status line under it, keys bound on the root."""

from __future__ import annotations

import os
import time

from .state import PlaybackState, play_loop, status_line

__all__ = ["open_tk", "play_tk", "DEFAULT_SIZE"]

#: Window image size when ``--size`` is not given.
DEFAULT_SIZE = (640, 360)


def open_tk():
    """A Tk root, or None when there is no display (DISPLAY unset, no tkinter, Tk fails)."""
    if not os.environ.get("DISPLAY"):
        return None
    try:
        import tkinter
    except ImportError:
        return None
    try:
        return tkinter.Tk()
    except tkinter.TclError:
        return None


def play_tk(root, render, state: PlaybackState, size=None, frames=None, title="") -> int:
    """Play in a Tk window until quit (Q, Escape, closing the window) or ``frames`` frames.

    Parameters
    ----------
    root : tkinter.Tk
        From :func:`open_tk`; destroyed on return.
    render : callable(state, (width, height)) -> PIL.Image.Image
        The frame at ``state.clip_time`` with ``state.method``.
    state : PlaybackState
    size : (int, int), optional
        Pixels; default :data:`DEFAULT_SIZE`.
    frames : int, optional
        Stop after this many frames.
    title : str
        Shown in the window title.

    Returns
    -------
    int
        Frames shown.
    """
    import tkinter
    from PIL import ImageTk

    size = size or DEFAULT_SIZE
    root.title(f"animkit play - {title}")
    photo = ImageTk.PhotoImage("RGB", size)
    tkinter.Label(root, image=photo, borderwidth=0).pack()
    status = tkinter.Label(root, anchor="w", font="TkFixedFont")
    status.pack(fill="x")
    tkinter.Label(root, anchor="w", text="space pause  \u2190/\u2192 step  m method  l loop  q quit").pack(fill="x")
    pressed = []
    root.bind("<Key>", lambda event: pressed.append(event.keysym))
    root.protocol("WM_DELETE_WINDOW", lambda: pressed.append("q"))

    def show(state, fps):
        photo.paste(render(state, size))
        status.configure(text=status_line(state, fps))
        root.update()

    def wait(seconds):
        # Tk events are pumped by hand so that the pacing loop is the same one as the terminal's.
        end = time.monotonic() + seconds
        while True:
            root.update()
            if pressed:
                for name in pressed:
                    state.key(name)
                pressed.clear()
                return
            remaining = end - time.monotonic()
            if remaining <= 0:
                return
            time.sleep(min(remaining, 0.005))

    try:
        return play_loop(state, show, wait, frames=frames)
    finally:
        root.destroy()
