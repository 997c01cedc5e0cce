"""animkit compare: a self-contained report.html, report.md, plots and metrics.json equal to the API's table."""

from __future__ import annotations

import argparse
import base64
import json
from html.parser import HTMLParser

import numpy as np
import pytest

import animkit
from animkit.bundled import clip_path
from animkit.compare import propagation, report, rotation_methods
from animkit.spatial import mat4


class _Collector(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.images, self.links, self.errors = [], [], [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        for key in ("src", "href"):
            if key in attrs and tag != "img":
                self.links.append(attrs[key])
        if tag not in ("img", "meta", "br", "hr", "link", "input"):
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()


def run_compare(argv):
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    return report.run(parser.parse_args(argv))


def drop_timing(obj):
    if isinstance(obj, dict):
        return {k: drop_timing(v) for k, v in obj.items() if k != "ns_per_sample"}
    if isinstance(obj, list):
        return [drop_timing(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def die_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare_die")
    # A bundled clip name in place of FILE; one small filmstrip frame keeps the test fast.
    assert run_compare(["tumbling_die", "--methods", "slerp,nlerp,euler,squad", "--samples-per-segment", "12",
                        "--frames", "2", "--size", "48x36", "-o", str(out)]) == 0
    return out


def test_outputs_exist(die_report):
    for name in ("report.html", "report.md", "metrics.json", "series.json", "velocity_0.png", "deviation_0.png",
                 "cost.png", "displacement.png", "filmstrip.png"):
        assert (die_report / name).stat().st_size > 0, name


def test_html_is_valid_and_self_contained(die_report):
    text = (die_report / "report.html").read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    parser = _Collector()
    parser.feed(text)
    parser.close()
    assert parser.errors == [] and parser.stack == []
    assert parser.links == []
    # Two plots per channel, cost, displacement, filmstrip.
    assert len(parser.images) == 5
    for src in parser.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_metrics_json_matches_the_api(die_report):
    metrics = json.loads((die_report / "metrics.json").read_text())
    asset = animkit.load(clip_path("tumbling_die"))
    clip = asset.clips[0]
    methods = ("slerp", "nlerp", "euler", "squad")
    table = rotation_methods(clip, methods, 12, names=asset.scene.names, timing=False)
    assert drop_timing(metrics["rotation_methods"]) == drop_timing(json.loads(json.dumps(table.to_dict(series=False))))
    series = json.loads((die_report / "series.json").read_text())
    assert drop_timing(series) == drop_timing(json.loads(json.dumps(table.to_dict())))
    for ch in metrics["rotation_methods"]["channels"]:
        for m in ch["methods"].values():
            assert m["ns_per_sample"] > 0
    prop = propagation(asset, clip, methods)
    assert metrics["propagation"] == json.loads(json.dumps(prop.to_dict()))
    assert metrics["clip"] == clip.name


def test_markdown_lists_every_method(die_report):
    md = (die_report / "report.md").read_text(encoding="utf-8")
    for method in ("slerp", "nlerp", "euler", "squad"):
        assert f"| {method} |" in md
    assert "![filmstrip](filmstrip.png)" in md


def test_propagation_lever_arm(tmp_path):
    # robot_arm: a rotation difference at a joint moves the links below it; slerp vs itself is 0
    # and matrix-slerp (the same curve) stays at rounding level.
    asset = animkit.load(clip_path("robot_arm"))
    prop = propagation(asset, asset.clips[0], ("slerp", "matrix-slerp", "nlerp"))
    assert np.all(prop.max_origin_displacement["slerp"] == 0)
    assert prop.max_origin_displacement["matrix-slerp"].max() < 1e-9
    assert prop.max_origin_displacement["nlerp"].max() > 1e-3
    # Second route: one pose at a time, world origins by chaining parent @ local TRS here.
    scene, clip = asset.scene, asset.clips[0]

    def origins(t, method):
        pose = clip.sample(float(t), method)
        local = np.array([mat4.trs(pose.translation[i], pose.rotation[i], pose.scale[i])
                          for i in range(scene.n_nodes)])
        world = {}

        def chain(i):
            if i not in world:
                p = scene.parent[i]
                world[i] = local[i] if p < 0 else chain(p) @ local[i]
            return world[i]

        return np.array([chain(i)[:3, 3] for i in prop.nodes])

    expected = np.max([np.linalg.norm(origins(t, "nlerp") - origins(t, "slerp"), axis=-1) for t in prop.times], axis=0)
    np.testing.assert_allclose(prop.max_origin_displacement["nlerp"], expected, rtol=1e-9, atol=1e-12)


def test_no_filmstrip_and_node_filter(tmp_path):
    assert run_compare(["robot_arm", "--methods", "slerp,nlerp", "--nodes", "1", "--frames", "0",
                        "-o", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert [c["node"] for c in metrics["rotation_methods"]["channels"]] == [1]
    assert not (tmp_path / "filmstrip.png").exists()
