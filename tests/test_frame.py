"""The design frame (``frame.yaml``, ``mbcdr_pin.config.frame``): every bad value names
the file, the key and the value; rails map [0, 1] onto themselves."""

from __future__ import annotations

import numpy as np
import pytest

from mbcdr_pin.config.frame import AnchorRail, load_frame, parse_frame
from mbcdr_pin.exceptions import ConfigError


def _cable(**kw):
    return {"cables": [{"name": "c0", **kw}]}


@pytest.mark.parametrize(("raw", "key", "words"), [
    ({"nope": 1}, "nope", "unknown key"),
    (_cable(anchor={"box": {"min": [0, 0, 0], "max": [1, 0, -1]}}),
     "cables[0].anchor.box.max[2]", "must be >="),
    (_cable(anchor={"segment": [[0, 0, 0]]}), "cables[0].anchor.segment", "two points"),
    (_cable(anchor={"segment": [[0, 0, 0], [0, 0, 0]]}), "cables[0].anchor.segment",
     "coincide"),
    (_cable(anchor={"point": [0, 0, 0], "box": {"min": [0, 0, 0], "max": [0, 0, 0]}}),
     "cables[0].anchor", "exactly one"),
    (_cable(anchor={"point": [0, 0, 1e4]}), "cables[0].anchor.point[2]", "within"),
    (_cable(anchor={"point": [0, "x", 0]}), "cables[0].anchor.point[1]", "number"),
    (_cable(attachment={"along": [0.8, 0.2]}), "cables[0].attachment.along[1]", ">="),
    (_cable(attachment={"along": 1.5}), "cables[0].attachment.along", "<= 1"),
    (_cable(attachment={"point": [0, 0, 0], "offset": [0, 0, 0]}),
     "cables[0].attachment.offset", "goes with 'along'"),
    (_cable(attachment={"along": 0.5, "offset": {"min": [0, 0, 0]}}),
     "cables[0].attachment.offset.max", "missing key"),
    ({"cables": [{"name": "a"}, {"name": "a"}]}, "cables[1].name", "duplicate"),
    ({"cables": [{"name": "a b"}]}, "cables[0].name", "letters"),
    ({"cond_max": 0.5}, "cond_max", "> 1"),
    ({"cable_clearance": -0.01}, "cable_clearance", ">= 0"),
    ({"keep_out": [{"min": [0, 0, 0]}]}, "keep_out[0].max", "missing key"),
    ({"cables": {"c0": {}}}, "cables", "list"),
])
def test_bad_frames_name_the_file_key_and_value(tmp_path, raw, key, words):
    with pytest.raises(ConfigError) as err:
        parse_frame(raw, tmp_path / "frame.yaml")
    assert err.value.key == key
    assert words in err.value.reason
    assert "frame.yaml" in str(err.value)


def test_a_frame_file_round_trip(tmp_path):
    path = tmp_path / "frame.yaml"
    path.write_text("relative_to: hip\ncable_clearance: 0.03\nkeep_out:\n"
                    "  - {min: [-1, -1, -1], max: [1, 1, 1]}\ncables:\n"
                    "  - name: a\n    anchor: {segment: [[0, 0, 0], [1, 0, 0]]}\n"
                    "  - name: b\n    anchor: {box: {min: [0, 0, 0], max: [1, 0, 2]}, "
                    "relative_to: world}\n    attachment: {link: l, along: [0.1, 0.9], "
                    "offset: {min: [0, 0, 0], max: [0.1, 0, 0]}}\n")
    frame = load_frame(path)
    assert frame.cable_clearance == 0.03 and frame.keep_out[0].relative_to == "hip"
    a, b = frame.cable("a"), frame.cable("b")
    assert a.anchor is not None and a.anchor.relative_to == "hip"
    assert b.anchor is not None and b.anchor.relative_to is None
    assert b.anchor.free_axes == (0, 2) and b.anchor.n_params == 2
    assert b.attachment is not None and b.attachment.n_params == 2
    assert frame.cable("other").anchor is None  # not listed: fixed
    with pytest.raises(ConfigError, match="unknown link"):
        frame.check_names(["a", "b"], ["hip"], ["hip"])
    with pytest.raises(ConfigError, match="file not found"):
        load_frame(tmp_path / "none.yaml")


def test_rails_map_the_unit_interval_onto_themselves(rng):
    seg = AnchorRail("segment", np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 0.0]))
    box = AnchorRail("box", np.array([-1.0, 0.5, 0.0]), np.array([1.0, 0.5, 3.0]))
    for rail in (seg, box):
        x = rng.random((50, rail.n_params))
        pts = rail.point(x)
        assert max(rail.distance(p) for p in pts) < 1e-12
        np.testing.assert_allclose(np.array([rail.parameters_of(p) for p in pts]), x,
                                   atol=1e-12)
    np.testing.assert_allclose(seg.point(np.array([[0.5]]))[0], [0.5, 1.0, 1.0])
    assert box.distance(np.array([2.0, 0.5, 4.0])) == pytest.approx(np.sqrt(2.0))
