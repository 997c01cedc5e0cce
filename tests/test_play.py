"""animkit play: the playback state machine, frame pacing, the half-block encoder, key parsing,
and headless runs in terminal mode (in-process, ``python -m animkit.play``, a pseudo-terminal)
plus a Tk run under Xvfb where Xvfb is installed.

Oracles: hand-computed clip times from the loop-mode definitions (clamp, modulo, triangle wave),
escape sequences written out by hand, a regex decoder of the terminal output compared with
``render_frame`` at the clip start, and the terminal attributes read back with termios.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import animkit
import animkit.play.terminal as play_terminal_module
from animkit.bundled import clip_path
from animkit.play import (
    FramePacer,
    PlaybackState,
    add_arguments,
    encode_halfblocks,
    main,
    parse_keys,
    play_loop,
    run,
    terminal_frame_size,
)

ROOT = Path(__file__).resolve().parent.parent
METHODS = ["slerp", "nlerp", "matrix-slerp", "euler", "squad"]  # the spec's order
HOME = "\x1b[H"
CELL = re.compile(r"\x1b\[38;2;(\d+);(\d+);(\d+)m\x1b\[48;2;(\d+);(\d+);(\d+)m\u2580")


def parse(argv):
    return add_arguments(argparse.ArgumentParser()).parse_args(argv)


def expected_local(total, d, loop):
    """Spec formulas for seconds of playback -> seconds into the clip."""
    if loop == "once":
        return min(max(total, 0.0), d)
    if loop == "repeat":
        return total - d * np.floor(total / d)
    phase = total - 2 * d * np.floor(total / (2 * d))
    return phase if phase <= d else 2 * d - phase


def decode_frame(text):
    """Pixels (H, W, 3) from one frame of half-block output (rows end with ESC[0m newline)."""
    rows = [row for row in text.split("\x1b[0m\n") if CELL.search(row)]
    cells = np.array([[tuple(map(int, m.groups())) for m in CELL.finditer(row)] for row in rows])
    image = np.empty((2 * cells.shape[0], cells.shape[1], 3), dtype=np.uint8)
    image[0::2], image[1::2] = cells[..., :3], cells[..., 3:]
    return image


# ---------------------------------------------------------------------------- state machine

def test_time_advances_and_pause_stops_it():
    state = PlaybackState(4.0, fps=30)
    state.advance(0.5)
    assert state.clip_time == pytest.approx(0.5)
    assert state.key("space") and state.paused
    state.advance(1.25)
    assert state.clip_time == pytest.approx(0.5)
    state.key("SPACE")
    assert not state.paused
    state.advance(0.25)
    assert state.clip_time == pytest.approx(0.75)


def test_step_moves_one_frame_only_while_paused():
    state = PlaybackState(2.0, fps=25, loop="repeat")
    state.advance(1.0)
    state.key("right")  # playing: arrows do nothing
    assert state.clip_time == pytest.approx(1.0)
    state.key("space")
    state.key("right")
    assert state.clip_time == pytest.approx(1.0 + 1 / 25)
    for _ in range(3):
        state.key("left")
    assert state.clip_time == pytest.approx(1.0 - 2 / 25)


def test_step_wraps_and_clamps_by_loop_mode():
    repeat = PlaybackState(2.0, fps=10, loop="repeat")
    repeat.key("space")
    repeat.key("left")
    assert repeat.clip_time == pytest.approx(1.9)  # one frame before the start = end - 1/fps
    once = PlaybackState(2.0, fps=10, loop="once")
    once.advance(100.0)  # held at the end however long it played ...
    once.key("space")
    once.key("left")  # ... so one step back is visible at once
    assert once.clip_time == pytest.approx(1.9)
    once.key("left")
    once.step(-100)
    assert once.clip_time == 0.0


def test_m_cycles_through_all_five_methods_and_wraps():
    state = PlaybackState(1.0, method="slerp")
    seen = []
    for _ in range(5):
        seen.append(state.method)
        assert state.key("m")
    assert seen == METHODS
    assert state.method == "slerp"
    state.key("M")  # Tk sends the keysym "M" with shift
    assert state.method == "nlerp"


def test_l_cycles_loop_modes_without_moving_the_picture():
    state = PlaybackState(2.0, loop="repeat")
    modes = []
    for _ in range(3):
        modes.append(state.loop)
        state.key("l")
    assert modes == ["repeat", "pingpong", "once"]
    assert state.loop == "repeat"
    # pingpong on its way back, at 2 - 0.5 = 1.5 s, then switch to once: still 1.5 s
    pingpong = PlaybackState(2.0, loop="pingpong")
    pingpong.advance(2.5)
    assert pingpong.clip_time == pytest.approx(1.5)
    pingpong.key("l")
    assert pingpong.loop == "once" and pingpong.clip_time == pytest.approx(1.5)
    pingpong.advance(0.25)  # and plays forwards from there
    assert pingpong.clip_time == pytest.approx(1.75)


@pytest.mark.parametrize("key", ["q", "Q", "escape", "Escape"])
def test_quit_keys(key):
    state = PlaybackState(1.0)
    assert not state.quit
    assert state.key(key)
    assert state.quit


def test_unknown_keys_are_ignored():
    state = PlaybackState(1.0)
    assert not state.key("x")
    assert (state.paused, state.quit, state.method, state.loop) == (False, False, "slerp", "repeat")


@pytest.mark.parametrize("loop, t, expected", [
    ("once", 1.5, 1.5), ("once", 2.0, 2.0), ("once", 7.3, 2.0),
    ("repeat", 1.5, 1.5), ("repeat", 2.0, 0.0), ("repeat", 4.5, 0.5),
    ("pingpong", 1.5, 1.5), ("pingpong", 2.0, 2.0), ("pingpong", 2.5, 1.5), ("pingpong", 4.0, 0.0),
    ("pingpong", 4.5, 0.5),
])
def test_loop_modes_at_the_clip_end(loop, t, expected):
    # A clip from 1 s to 3 s: clip time is start + the loop-mode position.
    state = PlaybackState(2.0, start=1.0, loop=loop)
    state.advance(t)
    assert state.clip_time == pytest.approx(1.0 + expected)
    assert state.at_end == (loop == "once" and t >= 2.0)


@pytest.mark.parametrize("loop", ["once", "repeat", "pingpong"])
def test_many_small_advances_match_the_loop_formula(loop):
    rng = np.random.default_rng(7)
    state = PlaybackState(1.7, start=0.3, loop=loop)
    total = 0.0
    for dt in rng.uniform(0.0, 0.4, size=200):
        state.advance(dt)
        total += dt
        assert state.clip_time == pytest.approx(0.3 + expected_local(total, 1.7, loop), abs=1e-9)


def test_no_animation_stays_at_zero():
    state = PlaybackState(0.0)
    state.advance(3.0)
    state.key("space")
    state.key("right")
    assert state.clip_time == 0.0


def test_state_rejects_bad_settings():
    with pytest.raises(ValueError):
        PlaybackState(1.0, method="lerp")
    with pytest.raises(ValueError):
        PlaybackState(1.0, loop="bounce")
    with pytest.raises(ValueError):
        PlaybackState(1.0, fps=0)


# --------------------------------------------------------------------------------- pacing

def test_pacer_sleeps_when_fast_and_skips_when_slow():
    pacer = FramePacer(10.0, now=0.0)  # frame slots every 0.1 s
    assert pacer.frame_done(0.02) == pytest.approx(0.08)  # fast: wait for the 0.1 slot
    # slow: the frame due at 0.1 ended at 0.35; slots 0.2 and 0.3 are gone, next is 0.4
    assert pacer.frame_done(0.35) == pytest.approx(0.05)
    assert pacer.skipped == 2
    assert pacer.frame_done(0.41) == pytest.approx(0.09)
    assert pacer.skipped == 2


def test_pacer_measures_the_achieved_rate():
    pacer = FramePacer(30.0, now=0.0)
    assert pacer.fps == 0.0
    for k in range(40):
        pacer.frame_done(k * 0.05)  # a steady 20 frames per second
    assert pacer.fps == pytest.approx(20.0)


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_loop_follows_wall_time_and_skips_frames_when_rendering_is_slow():
    clock, state, shown, waits = FakeClock(), PlaybackState(10.0, fps=10), [], []

    def show(state, fps):
        shown.append(state.clip_time)
        clock.now += 0.25  # rendering takes 2.5 frame periods

    def wait(seconds):
        waits.append(seconds)
        clock.now += max(seconds, 0.0)

    assert play_loop(state, show, wait, clock=clock, frames=5) == 5
    # Playback starts once the first frame is up (t0).  The second frame is due one period
    # later; from then on each frame takes 0.25 s and waits for the next free 0.1 s slot, so
    # frames land 0.3 s apart and show wall time since t0.
    assert shown == pytest.approx([0.0, 0.1, 0.4, 0.7, 1.0])
    assert waits == pytest.approx([0.1, 0.05, 0.05, 0.05])


def test_loop_sleeps_to_the_frame_rate_when_rendering_is_fast():
    clock, state, shown = FakeClock(), PlaybackState(10.0, fps=20), []

    def show(state, fps):
        shown.append(state.clip_time)
        clock.now += 0.01

    def wait(seconds):
        clock.now += seconds

    play_loop(state, show, wait, clock=clock, frames=6)
    assert np.diff(shown) == pytest.approx(np.full(5, 0.05))


def test_loop_stops_on_quit_and_at_the_end_of_once():
    clock, state = FakeClock(), PlaybackState(10.0, fps=10)
    presses = iter(["space", "m", "q"])

    def wait(seconds):
        clock.now += seconds
        state.key(next(presses))

    assert play_loop(state, lambda s, f: None, wait, clock=clock) == 3
    assert state.paused and state.method == "nlerp"

    clock, state = FakeClock(), PlaybackState(0.35, fps=10, loop="once")
    times = []
    n = play_loop(state, lambda s, f: times.append(s.clip_time), lambda s: setattr(clock, "now", clock.now + s),
                  clock=clock, stop_at_end=True)
    assert times[-1] == pytest.approx(0.35) and n == 5


# ------------------------------------------------------------------------ terminal encoding

def test_halfblock_encoder_on_a_hand_made_2x2_image():
    image = np.array([[[255, 0, 0], [0, 255, 0]],
                      [[0, 0, 255], [1, 2, 3]]], dtype=np.uint8)
    expected = ("\x1b[38;2;255;0;0m\x1b[48;2;0;0;255m\u2580"
                "\x1b[38;2;0;255;0m\x1b[48;2;1;2;3m\u2580"
                "\x1b[0m\n")
    assert encode_halfblocks(image) == expected


def test_halfblock_encoder_odd_height_and_pil_rgba():
    from PIL import Image

    pixels = np.array([[[10, 20, 30, 255]], [[40, 50, 60, 128]], [[70, 80, 90, 0]]], dtype=np.uint8)
    expected = ("\x1b[38;2;10;20;30m\x1b[48;2;40;50;60m\u2580\x1b[0m\n"
                "\x1b[38;2;70;80;90m\x1b[49m\u2580\x1b[0m\n")
    assert encode_halfblocks(pixels) == expected
    assert encode_halfblocks(Image.fromarray(pixels, "RGBA")) == expected


def test_parse_keys():
    data = b" q\x1b[C\x1b[D\x1bOC\x1b[15~M\x1bL"
    assert parse_keys(data) == ["space", "q", "right", "left", "right", "m", "escape", "l"]
    assert parse_keys(b"\x1b") == ["escape"]


def test_terminal_frame_size_keeps_a_status_line():
    assert terminal_frame_size(80, 24) == (80, 46)
    assert terminal_frame_size(0, 1) == (1, 2)


# -------------------------------------------------------------------------- headless runs

def test_run_terminal_prints_ten_frames(capsys):
    assert run(parse(["robot_arm", "--mode", "terminal", "--frames", "10", "--size", "24x16"])) == 0
    out = capsys.readouterr().out
    assert out.count(HOME) == 10
    assert out.startswith("\x1b[?25l") and out.endswith("\x1b[?25h")  # cursor hidden, restored
    assert "\x1b[2J" not in out  # no screen clear with --frames
    frames = out.split(HOME)[1:]
    for frame in frames:
        assert len(CELL.findall(frame)) == 24 * 8
    statuses = [re.search(r"t +([\d.]+)/4\.00 s +slerp +repeat", f) for f in frames]
    times = [float(m.group(1)) for m in statuses]
    assert times[0] == 0.0 and all(0.0 <= t <= 4.0 for t in times)
    # The first frame is the clip start, exactly as render_frame draws it (play's default aa=4).
    asset = animkit.load(clip_path("robot_arm"))
    want = np.asarray(animkit.render_frame(asset, asset.clips[0].start, size=(24, 16), aa=4).convert("RGB"))
    np.testing.assert_array_equal(decode_frame(frames[0]), want)


def test_main_with_options_in_process(capsys):
    argv = ["gimbal", "--mode", "terminal", "--frames", "3", "--size", "8x5", "--animation", "0",
            "--method", "squad", "--loop", "once", "--fps", "60"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count(HOME) == 3 and "squad" in out and "once" in out
    first = out.split(HOME)[1]
    assert first.count("\u2580") == 8 * 3  # odd height: 3 character rows ...
    assert first.count("\x1b[49m") == 8  # ... the last with the default background below


def test_auto_mode_without_display_uses_the_terminal(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["robot_arm", "--frames", "2", "--size", "6x4"]) == 0
    assert capsys.readouterr().out.count(HOME) == 2


def test_errors_are_one_line_with_exit_status_1(capsys, monkeypatch):
    assert main(["no_such_clip", "--frames", "1", "--mode", "terminal"]) == 1
    assert "neither a file nor a bundled clip" in capsys.readouterr().err
    assert main(["robot_arm", "--animation", "7", "--frames", "1", "--mode", "terminal"]) == 1
    assert "does not exist" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["robot_arm", "--mode", "tk", "--frames", "1"]) == 1
    assert "display" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["robot_arm", "--size", "12"])


def test_python_dash_m_runs_headless():
    proc = subprocess.run(
        [sys.executable, "-m", "animkit.play", "robot_arm", "--mode", "terminal", "--frames", "10",
         "--size", "24x16"],
        cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr.decode()
    out = proc.stdout.decode("utf-8")
    assert out.count(HOME) == 10
    assert len(CELL.findall(out)) == 10 * 24 * 8


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_keys_from_a_tty_in_cbreak_mode_and_settings_restored(capsys, monkeypatch):
    termios = pytest.importorskip("termios")
    master, slave = os.openpty()
    tty_in = os.fdopen(slave, "r")

    shown_paused = threading.Event()
    status_line = play_terminal_module.status_line

    def spy(state, fps):
        if state.paused and state.method == "nlerp":
            shown_paused.set()
        return status_line(state, fps)

    monkeypatch.setattr(play_terminal_module, "status_line", spy)

    def type_keys():
        # Entering cbreak mode flushes pending input, so type only once it is in effect.
        deadline = time.monotonic() + 20
        while termios.tcgetattr(slave)[3] & termios.ICANON and time.monotonic() < deadline:
            time.sleep(0.005)
        os.write(master, b" m")  # pause, next method ...
        shown_paused.wait(20)
        os.write(master, b"q")  # ... and quit once a frame has shown both

    try:
        before = termios.tcgetattr(slave)
        assert before[3] & termios.ICANON and before[3] & termios.ECHO
        monkeypatch.setattr(sys, "stdin", tty_in)
        typist = threading.Thread(target=type_keys)
        typist.start()
        # --frames only bounds the test should the keys never arrive.
        assert run(parse(["robot_arm", "--mode", "terminal", "--size", "6x4", "--frames", "300"])) == 0
        typist.join()
        assert termios.tcgetattr(slave) == before  # cbreak undone
    finally:
        tty_in.close()
        os.close(master)
    out = capsys.readouterr().out
    assert out.count(HOME) < 300  # quit by the Q key, not by --frames
    frames = out.split(HOME)[1:]
    assert "slerp" in frames[0] and "paused" not in frames[0]
    assert re.search(r"nlerp +repeat .*paused", frames[-1])
    assert out.endswith("\x1b[?25h")


@pytest.fixture(scope="module")
def xvfb_display():
    """The display of a private Xvfb server (skips where Xvfb or tkinter is missing)."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed")
    pytest.importorskip("tkinter")
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "320x240x24",
                               "-nolisten", "tcp"], pass_fds=(write,),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()  # Xvfb writes the display number it picked
    if not number:
        server.kill()
        server.wait()
        pytest.skip("Xvfb did not start")
    yield f":{number}"
    server.kill()
    server.wait()


def test_tk_window_under_xvfb(xvfb_display):
    proc = subprocess.run(
        [sys.executable, "-m", "animkit.play", "robot_arm", "--mode", "tk", "--frames", "3",
         "--size", "64x48"],
        cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, timeout=120,
        env={**os.environ, "DISPLAY": xvfb_display},
    )
    assert proc.returncode == 0, proc.stderr.decode()
    assert HOME not in proc.stdout.decode()  # it played in the window, not the terminal


def test_tk_keys_status_line_and_pixels(xvfb_display, monkeypatch):
    import tkinter

    from PIL import Image

    from animkit.play import open_tk, play_tk

    monkeypatch.setenv("DISPLAY", xvfb_display)
    root = open_tk()
    assert root is not None
    state = PlaybackState(4.0, fps=30)
    seen = {}
    sent = []

    def press(*keys):
        for key in keys:
            root.event_generate(f"<KeyPress-{key}>", when="tail")

    def look_then_quit():
        labels = [w for w in root.winfo_children() if isinstance(w, tkinter.Label)]
        seen["texts"] = [w.cget("text") for w in labels]
        photo = next(w.cget("image") for w in labels if w.cget("image"))
        seen["pixel"] = root.tk.call(photo, "get", 5, 7)
        seen["size"] = (root.tk.call("image", "width", photo), root.tk.call("image", "height", photo))
        press("Escape")

    def render(state, size):
        # Driven by the frames, never by timers, so a busy machine only makes it slower: the
        # keys go out once the window is mapped and has the focus (no window manager under
        # Xvfb gives it one), and the window is looked at on the first frame drawn after all
        # of them took effect (after_idle runs once this frame's status line is set).
        if not sent:
            if root.winfo_ismapped() and root.focus_get() is not None:
                press("space", "m", "M", "L")
                sent.append(True)
            else:
                root.focus_force()
        elif state.paused and state.method == "matrix-slerp" and state.loop == "pingpong" and not seen:
            seen["scheduled"] = True
            root.after_idle(look_then_quit)
        return Image.new("RGB", size, (200, 10, 30))

    # --frames only bounds the test should the keys never arrive.
    assert 1 < play_tk(root, render, state, size=(32, 24), frames=300) < 300
    assert state.quit and state.paused and state.method == "matrix-slerp" and state.loop == "pingpong"
    assert tuple(int(v) for v in seen["pixel"]) == (200, 10, 30)
    assert tuple(int(v) for v in seen["size"]) == (32, 24)
    assert any(re.search(r"matrix-slerp +pingpong .*fps +paused", t) for t in seen["texts"])
