"""Export faults a reliability pass found (issue 14): scripts without a main guard, the frame rate
of the sampled times, interrupts, dead parents, concurrent exports, damaged journals, limits."""

import io
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import weakref
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from animkit.errors import AnimkitError, ExportError
from animkit.export import FrameJob, export, frame_count, frame_times
from animkit.export.animated import check_memory
from animkit.export.progress import Progress
from animkit.export.result import ExportInterrupted
from animkit.export.sequence import JOURNAL_NAME

from export_fakes import MovingRect, rendered_times

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TIMES = frame_times(0.0, 11 / 30, 30)  # 12 frames
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(HERE)]))


def _children(pid):
    """Pids whose parent is ``pid`` (Linux /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry))
    return found


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_until(condition, seconds, what):
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


linux_only = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


# --- item 1: a plain script, and the frame rate of the sampled times ---------------------------


def test_export_from_a_script_without_main_guard_uses_pool_workers(tmp_path):
    script = tmp_path / "plain.py"
    script.write_text(textwrap.dedent(f"""
        from export_fakes import MovingRect
        from animkit.export import export, frame_times
        result = export(MovingRect(), {str(tmp_path / 'out.webp')!r}, times=frame_times(0.0, 1.0, 8),
                        workers=2, progress=False)
        print("exported", result.rendered)
    """))
    done = subprocess.run([sys.executable, str(script)], env=ENV, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    # Once, not once per worker, and without the spawn bootstrapping RuntimeError.
    assert done.stdout.splitlines() == ["exported 9"] and "Error" not in done.stderr
    with Image.open(tmp_path / "out.webp") as im:
        assert im.n_frames == 9


@pytest.mark.parametrize("fmt", ["webp", "gif"])
def test_playback_rate_follows_the_sampled_times(tmp_path, fmt):
    out = tmp_path / f"a.{fmt}"
    times = frame_times(0.0, 1.0, 10)  # 11 frames sampled at 10 fps
    export(MovingRect(), out, times=times, workers=1, progress=False)
    with Image.open(out) as im:
        total = 0
        for i in range(im.n_frames):
            im.seek(i)
            im.convert("RGBA")
            total += im.info["duration"]
    assert total == 1100  # 11 frames of 100 ms: as long as sampled, not 11/30 s


def test_a_rate_that_contradicts_the_times_is_refused(tmp_path):
    with pytest.raises(ExportError, match=r"sampled at 24 fps but fps=30"):
        export(MovingRect(), tmp_path / "a.gif", times=frame_times(0.0, 1.0, 24), fps=30, workers=1,
               progress=False)
    assert list(tmp_path.iterdir()) == []


# --- item 6: interrupts and dead parents --------------------------------------------------------


@linux_only
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_stops_the_workers_instead_of_waiting_for_their_chunks(tmp_path, sig):
    # 48 frames of 1 s in 2 workers: chunks of 6 frames (6 s), so waiting for the running
    # chunks instead of stopping the workers would take longer than the bound below.
    out = tmp_path / "out"
    script = textwrap.dedent(f"""
        import signal, sys
        from export_fakes import MovingRect
        from animkit.export import export, frame_times
        signal.signal(signal.SIGTERM, signal.default_int_handler)
        try:
            export(MovingRect(delay=1.0), {str(out)!r}, times=frame_times(0.0, 47 / 30, 30), workers=2,
                   progress=False)
        except KeyboardInterrupt as exc:
            print(type(exc).__name__, exc)
            sys.exit(130)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        _wait_until(lambda: len(_children(proc.pid)) >= 3, 60, "the pool did not start")  # 2 workers + tracker
        time.sleep(1.0)
        workers = _children(proc.pid)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=4)  # less than the chunks' 6 s
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert stdout.startswith("ExportInterrupted interrupted: ") and "run again with --resume" in stdout
    assert "Traceback" not in stderr
    _wait_until(lambda: not any(_alive(p) for p in workers), 5, "workers still running")


@linux_only
def test_sigkill_of_the_parent_leaves_no_workers(tmp_path):
    script = textwrap.dedent(f"""
        from export_fakes import MovingRect
        from animkit.export import export, frame_times
        export(MovingRect(delay=0.5), {str(tmp_path / 'out')!r}, times=frame_times(0.0, 1.0, 30), workers=2,
               progress=False)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], env=ENV, stderr=subprocess.DEVNULL)
    try:
        _wait_until(lambda: len(_children(proc.pid)) >= 3, 60, "the pool did not start")
        time.sleep(0.5)  # the workers' initializer has run
        children = _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
    # The workers and the resource tracker go with the parent.
    _wait_until(lambda: not any(_alive(p) for p in children), 10, f"still running: {children}")


# --- item 7: one export per folder ---------------------------------------------------------------


def test_a_second_export_into_a_busy_folder_fails_at_once(tmp_path):
    out = tmp_path / "out"
    script = (
        "from export_fakes import MovingRect\n"
        "from animkit.export import export, frame_times\n"
        f"export(MovingRect(delay=0.1), {str(out)!r}, times=frame_times(0.0, 29 / 30, 30), workers=1, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], env=ENV)
    try:
        _wait_until(lambda: (out / JOURNAL_NAME).exists(), 60, "the first export did not start")
        with pytest.raises(ExportError, match="another export is writing into it"):
            export(MovingRect(size=(20, 16)), out, times=TIMES, workers=1, progress=False)
        assert proc.wait(timeout=60) == 0
    finally:
        proc.kill()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and manifest["frame_count"] == 30
    for record in manifest["frames"]:  # every frame is the first export's, none the second's
        with Image.open(out / record["file"]) as im:
            assert im.size == (32, 24)
    # Once the first export is done the folder is free again.
    export(MovingRect(), out, times=TIMES, workers=1, progress=False)


# --- item 8: a damaged journal -------------------------------------------------------------------


@pytest.mark.parametrize("damage", ["bad byte", "torn line", "binary garbage"])
def test_resume_recovers_from_a_damaged_journal(tmp_path, damage):
    out, log = tmp_path / "out", tmp_path / "log"
    log.mkdir()
    with pytest.raises(KeyboardInterrupt):
        export(MovingRect(interrupt_at=float(TIMES[6])), out, times=TIMES, workers=1, progress=False)
    journal = out / JOURNAL_NAME
    lines = journal.read_bytes().splitlines(keepends=True)
    assert len(lines) == 6
    if damage == "bad byte":  # one byte of frame 2's line is no longer UTF-8
        lines[2] = lines[2][:10] + b"\xff" + lines[2][11:]
    elif damage == "torn line":
        lines[2] = lines[2][:-20] + b"\n"
    else:
        lines.insert(3, bytes(range(256)) + b"\n")
    journal.write_bytes(b"".join(lines))
    result = export(MovingRect(log_dir=str(log)), out, times=TIMES, workers=1, resume=True, progress=False)
    # Frame 2's record is lost with the damage (unless only garbage was added): it is redone.
    lost = [] if damage == "binary garbage" else [2]
    assert rendered_times(log) == sorted(float(TIMES[i]) for i in lost + list(range(6, 12)))
    assert result.skipped == 6 - len(lost)
    reference = tmp_path / "reference"
    export(MovingRect(), reference, times=TIMES, workers=1, progress=False)
    assert {p.name: p.read_bytes() for p in out.glob("frame_*.png")} == \
        {p.name: p.read_bytes() for p in reference.glob("frame_*.png")}


# --- item 9: limits before work -------------------------------------------------------------------


def test_frame_count_is_limited_before_anything_is_allocated():
    with pytest.raises(ExportError, match=r"4,000,000,001 frames; an export has at most 1,000,000"):
        frame_times(0.0, 4.0, 1e9)
    with pytest.raises(ExportError, match=r"at most 1,000,000"):
        frame_count(1e12, 30)


def test_animated_images_refuse_what_would_not_fit_and_say_how_much_it_needs():
    # 16 frames at 4096x4096 hold 16 * 4096**2 * (4 + 4) bytes in a WebP encoder.
    need = 16 * 4096 * 4096 * 8
    with pytest.raises(ExportError, match=rf"16-frame 4096x4096 WEBP needs about {need / 1e9:.3g} GB"):
        check_memory(16, (4096, 4096), "webp", limit=need - 1)
    check_memory(16, (4096, 4096), "webp", limit=need)
    for streamed in ("apng", "mp4"):
        check_memory(10**6, (4096, 4096), streamed, limit=1)


def test_apng_is_streamed_holding_one_frame(tmp_path):
    # Frames reach the writer one by one; each is released once the next one is written.
    from animkit.export import animated

    times = frame_times(0.0, 1.0, 10)
    frames = ((i, np.asarray(MovingRect().render(t))) for i, t in enumerate(times))
    alive = []

    def tracked():
        for index, rgba in frames:
            alive.append(weakref.ref(rgba))
            yield index, rgba
            assert sum(ref() is not None for ref in alive) <= 2  # this frame and the previous one

    animated._write_apng(tracked(), len(times), tmp_path / "a.png", 10)
    with Image.open(tmp_path / "a.png") as im:
        assert im.n_frames == len(times)
        for i, t in enumerate(times):
            im.seek(i)
            np.testing.assert_array_equal(np.asarray(im.convert("RGBA"))[..., 3], np.asarray(MovingRect().render(t))[..., 3])


def test_export_checks_memory_before_rendering(tmp_path, monkeypatch):
    monkeypatch.setattr("animkit.export.animated.memory_limit", lambda: 1000)
    log = tmp_path / "log"
    log.mkdir()
    with pytest.raises(ExportError, match="needs about"):
        export(MovingRect(log_dir=str(log)), tmp_path / "a.gif", times=TIMES, workers=1, progress=False)
    assert os.listdir(log) == []  # nothing rendered
    assert not (tmp_path / "a.gif").exists()


def test_frame_job_refuses_oversized_frames_with_the_limit():
    with pytest.raises(ExportError, match=r"at most 67,108,864"):
        FrameJob("x.glb", size=(99999, 99999))
    with pytest.raises(ExportError, match="whole numbers"):
        FrameJob("x.glb", size=(2.5, 3))


# --- item 11: every bad argument is an AnimkitError ------------------------------------------------


@pytest.mark.parametrize("kwargs", [
    {"format": "jpg"}, {"fps": float("nan")}, {"fps": -1}, {"workers": 0}, {"workers": 2.5},
    {"times": [0.0, float("nan")]}, {"times": []}, {"times": "abc"},
])
def test_bad_export_arguments_raise_animkit_errors(tmp_path, kwargs):
    args = {"times": TIMES, "workers": 1, "progress": False, **kwargs}
    with pytest.raises(AnimkitError):
        export(MovingRect(), tmp_path / "out", **args)


@pytest.mark.parametrize("name,fmt,match", [
    ("x.jpg", None, r"'\.jpg' is not an output format"), ("x.gif", "png", "names a GIF file but the format is png"),
    ("x.webp", "gif", "names a WEBP file"),
])
def test_output_names_that_contradict_the_format_are_refused(tmp_path, name, fmt, match):
    with pytest.raises(ExportError, match=match):
        export(MovingRect(), tmp_path / name, times=TIMES, format=fmt, workers=1, progress=False)
    assert list(tmp_path.iterdir()) == []


# --- item 2: an honest ETA --------------------------------------------------------------------------


def test_eta_is_measured_after_the_first_frame(monkeypatch):
    # 20 s before the first frame (numba compiling), then one frame per second.
    now = [0.0]
    monkeypatch.setattr("animkit.export.progress.time.monotonic", lambda: now[0])
    stream = io.StringIO()
    bar = Progress(10, stream=stream, every=1)
    for t in (20.0, 21.0, 22.0, 23.0):
        now[0] = t
        bar.update()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "frames 1/10 (first frames done; measuring the rate)"
    # 3 frames in the 3 s since the first: 1 frame/s and 6 s to go, not 4/23 frames/s and ~35 s.
    assert lines[-1] == "frames 4/10 (1.0 frames/s, ETA 6.0 s)"


def test_streamed_apng_decodes_in_ffmpeg(tmp_path):
    # A second decoder besides Pillow: ffmpeg's APNG demuxer counts every frame and the duration.
    ffmpeg = pytest.importorskip("imageio_ffmpeg").get_ffmpeg_exe()
    out = tmp_path / "a.apng"
    export(MovingRect(), out, times=frame_times(0.0, 1.0, 10), workers=1, progress=False)
    done = subprocess.run([ffmpeg, "-hide_banner", "-i", str(out), "-f", "null", "-"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    progress = done.stderr.strip().splitlines()[-1]
    assert re.search(r"frame=\s*11\b", progress) and "time=00:00:01.10" in progress
