"""Parallel rendering: pools and Dask give the bytes of a single-process render."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from animkit.errors import ExportError
from animkit.export import export, frame_times
from animkit.export import parallel
from animkit.export.parallel import render_frames

from export_fakes import MovingRect, rendered_times

TIMES = frame_times(0.0, 11 / 30, 30)


def _contents(folder):
    return {p.name: p.read_bytes() for p in Path(folder).iterdir()}


def test_every_index_comes_back_once_with_its_own_frame():
    got = dict(render_frames(MovingRect(), TIMES, range(12), kind="rgba", workers=2))
    assert sorted(got) == list(range(12))
    for i in (0, 7, 11):
        assert np.array_equal(got[i], np.asarray(MovingRect().render(TIMES[i])))


def test_default_workers_is_cpu_count(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    export(MovingRect(), tmp_path / "auto", times=TIMES, fps=30, progress=False)
    export(MovingRect(), tmp_path / "one", times=TIMES, fps=30, workers=1, progress=False)
    assert _contents(tmp_path / "auto") == _contents(tmp_path / "one")


def test_worker_errors_reach_the_caller(tmp_path):
    with pytest.raises(TypeError):
        list(render_frames(MovingRect(size=None), TIMES, range(4), workers=2))


def test_dask_local_cluster_matches_local_render(tmp_path):
    distributed = pytest.importorskip("distributed")
    export(MovingRect(), tmp_path / "local", times=TIMES, fps=30, workers=1, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        result = export(MovingRect(), tmp_path / "dask", times=TIMES, fps=30, dask=cluster.scheduler_address, progress=False)
        with distributed.Client(cluster) as client:
            export(MovingRect(), tmp_path / "client.gif", times=TIMES, fps=30, dask=client, progress=False)
            assert client.status == "running"  # a client passed in is not closed
    assert result.rendered == 12
    assert _contents(tmp_path / "local") == _contents(tmp_path / "dask")
    export(MovingRect(), tmp_path / "local.gif", times=TIMES, fps=30, workers=1, progress=False)
    assert (tmp_path / "local.gif").read_bytes() == (tmp_path / "client.gif").read_bytes()


def test_dask_missing_gives_install_hint(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ExportError, match=r"pip install 'animkit\[distributed\]'"):
        export(MovingRect(), tmp_path / "out", times=TIMES, fps=30, dask="tcp://127.0.0.1:1", progress=False)


@pytest.mark.parametrize("cold", [True, False])
def test_a_cold_cache_renders_the_first_frame_here_then_the_pool(tmp_path, monkeypatch, cold):
    # With numba's cache cold the first frame compiles in this process, so the workers find the
    # kernels cached instead of each compiling them.
    monkeypatch.setattr(parallel, "kernels_cold", lambda: cold)
    log = tmp_path / "log"
    log.mkdir()
    got = dict(render_frames(MovingRect(log_dir=str(log)), TIMES, range(6), kind="rgba", workers=2))
    assert sorted(got) == list(range(6))
    here = sorted(float(name.split("-")[0]) for name in os.listdir(log) if name.split("-")[1] == str(os.getpid()))
    assert here == ([TIMES[0]] if cold else [])
    assert rendered_times(log) == sorted(TIMES[:6])
