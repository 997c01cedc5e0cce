"""Progress: a tqdm bar with rate and ETA on a terminal, a line per N frames elsewhere."""

import io
import re

from animkit.export import export, frame_times
from animkit.export.progress import Progress

from export_fakes import MovingRect


class FakeTTY(io.StringIO):
    def isatty(self):
        return True


def test_quiet_mode_writes_one_line_per_n_frames(monkeypatch):
    now = [0.0]
    monkeypatch.setattr("animkit.export.progress.time.monotonic", lambda: now[0])
    stream = io.StringIO()
    with Progress(25, stream=stream, every=10) as bar:
        for k in range(25):
            now[0] = 0.5 * k
            bar.update()
    lines = stream.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == ["frames 10/25", "frames 20/25", "frames 25/25"]
    assert all(re.search(r"\d+\.\d frames/s", line) for line in lines)
    assert "ETA" in lines[0] and "ETA" not in lines[-1]


def test_default_interval_is_a_tenth():
    stream = io.StringIO()
    bar = Progress(100, stream=stream)
    bar.update(100)
    assert len(stream.getvalue().splitlines()) == 1
    stream = io.StringIO()
    bar = Progress(100, stream=stream)
    for _ in range(100):
        bar.update()
    assert len(stream.getvalue().splitlines()) == 10


def test_resumed_frames_count_towards_the_total():
    stream = io.StringIO()
    bar = Progress(10, initial=6, stream=stream, every=2)
    bar.update(4)
    assert stream.getvalue().startswith("frames 10/10")


def test_terminal_gets_a_bar_with_rate_and_eta():
    stream = FakeTTY()
    with Progress(8, stream=stream) as bar:
        for _ in range(8):
            bar.update()
    text = stream.getvalue()
    assert "8/8" in text and "frames/s" in text and "<" in text  # tqdm's elapsed<remaining


def test_disabled_writes_nothing():
    stream = FakeTTY()
    bar = Progress(5, stream=stream, enabled=False)
    bar.update(5)
    bar.close()
    assert stream.getvalue() == ""


def test_export_reports_on_stderr(tmp_path, capsys):
    export(MovingRect(), tmp_path / "out", times=frame_times(0, 0.3, 30), fps=30, workers=1)
    err = capsys.readouterr().err
    assert "frames 10/10" in err


def test_a_burst_of_frames_is_not_a_rate(monkeypatch):
    # A chunk of frames handed back at once: no rate until it has been measured for a while.
    now = [5.0]
    monkeypatch.setattr("animkit.export.progress.time.monotonic", lambda: now[0])
    stream = io.StringIO()
    bar = Progress(10, stream=stream, every=1)
    for t in (5.0, 5.00001, 5.00002, 6.0):
        now[0] = t
        bar.update()
    lines = stream.getvalue().splitlines()
    assert lines[:3] == [f"frames {k}/10 (first frames done; measuring the rate)" for k in (1, 2, 3)]
    assert lines[3] == "frames 4/10 (3.0 frames/s, ETA 2.0 s)"
