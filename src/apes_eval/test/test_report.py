"""The mission report: the page of a mission folder links every figure it names, each one decodes as an image, and
the tables carry the mission's figures beside the thesis's; a stored place's report draws every node."""

import json
from collections import Counter
from html.parser import HTMLParser

import cv2
import numpy as np
import pytest

from apes_eval.report import html_report, write_html_report, write_place_report
from spm.graph import SceneGraph


class Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.src, self.cells = [], []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.src.append(dict(attrs)["src"])

    def handle_data(self, data):
        self.cells.append(data.strip())


SUMMARY = {
    "scene": "lab",
    "wall_s": 12.5,
    "frames": 100,
    "base_points": [
        {
            "base_point": b,
            "movements": 5 + b,
            "path_ratio": 1.1,
            "objects_found": 0.75,
            "objects": 8,
            "candidates_per_fixation": 12.0,
            "labelled_fixations": 5 + b,
            "labels": {"chair": 3, "unknown": 9},
            "missed": ["bin"],
        }
        for b in (0, 1)
    ],
    "spm": {"nodes": 7, "edges": 5, "labels": {"chair": 4, "table": 3}},
}


def test_the_page_links_each_figure_and_each_decodes(tmp_path):
    for name in ("panorama_scanpath_b0.png", "panorama_scanpath_b1.png", "spm_panorama.png"):
        cv2.imwrite(str(tmp_path / name), np.full((20, 30, 3), 128, np.uint8))
    (tmp_path / "summary.json").write_text(json.dumps(SUMMARY))
    page = write_html_report(tmp_path)
    parser = Images()
    parser.feed(page.read_text())
    assert parser.src == ["panorama_scanpath_b0.png", "panorama_scanpath_b1.png", "spm_panorama.png"]
    for src in parser.src:
        assert cv2.imread(str(tmp_path / src)) is not None
    text = " ".join(parser.cells)
    assert "81" in text and "61" in text  # the thesis's laboratory SPM beside the mission's
    assert "chair 3, unknown 9" not in text  # labels are a table, not a dict dump
    assert "1.100" in text and "0.750" in text


def test_a_missing_figure_is_said_not_linked(tmp_path):
    page = html_report(tmp_path, SUMMARY)
    assert "<img" not in page and "spm_panorama.png was not written" in page


def test_a_folder_without_a_summary_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no mission summary"):
        write_html_report(tmp_path)
    (tmp_path / "summary.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a mission summary"):
        write_html_report(tmp_path)


def test_place_report_draws_every_node(tmp_path):
    g = SceneGraph(
        np.radians([[10.0, 0.0], [-20.0, 5.0], [40.0, -10.0]]),
        ["cup", "book", "cup"],
        [3, 5, 2],
        [Counter(cup=3), Counter(book=5), Counter(cup=2)],
        [0.9, 0.8, 0.7],
        edges={(0, 1)},
    )
    page = write_place_report(tmp_path, "lab", g)
    img = cv2.imread(str(tmp_path / "spm.png"))
    assert img is not None and img.shape[1] == int(round((40 + 20 + 20 + 20) / 0.25))  # pan span + margins
    parser = Images()
    parser.feed(page.read_text())
    assert parser.src == ["spm.png"] and "book" in parser.cells and "3 nodes, 1 edges" in " ".join(parser.cells)


def test_a_bag_that_cannot_be_evaluated_is_a_one_line_error(tmp_path):
    from apes_eval.bag_eval import BagError, eval_place_model_bag

    with pytest.raises(BagError, match="no such bag"):
        eval_place_model_bag(tmp_path / "none.bag")
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"not a bag at all" * 10)
    with pytest.raises(BagError, match="not a readable bag") as err:
        eval_place_model_bag(bad)
    assert "\n" not in str(err.value) and bad.read_bytes() == b"not a bag at all" * 10


def test_table_2_1_sets_the_missions_discovery_beside_the_theses(tmp_path):
    disc = {"candidates_per_frame": 14.25, "recall": 0.8125, "precision": 0.4375, "precision_pooled": 0.375}
    page = html_report(tmp_path, SUMMARY | {"spm_figures": {"discovery": disc | {"frames": 9}}})
    parser = Images()
    parser.feed(page)
    cells = parser.cells
    row = cells.index("recall")
    assert cells[row + 1 : row + 5] == ["0.200", "0.550", "0.530", "0.812"]  # [15] x2, the thesis, this mission
    row = cells.index("object candidates / frame")
    assert cells[row + 1 : row + 5] == ["50", "200", "21", "14.2"]
    assert "explored fixations" in page and "0.375" in page and "Table 4.1" in page


def test_table_3_2_counts_every_label_given(tmp_path):
    from apes_eval.recognition import figures

    # A place without sofas: one chair named sofa, a wall named table.
    truth = ["chair", "chair", "chair", "table", "unknown", "unknown"]
    pred = ["chair", "sofa", "chair", "table", "table", "unknown"]
    rec = figures(truth, pred, ["chair", "sofa", "table", "unknown"], "unknown")
    page = html_report(tmp_path, SUMMARY | {"spm_figures": {"nodes": 2, "recognition": rec}})
    parser = Images()
    parser.feed(page)
    cells = parser.cells[parser.cells.index("precision (every label)") :]  # Table 3.2 on
    row = cells.index("sofa")  # a class named where it does not occur has its row, precision 0
    assert cells[row : row + 5] == ["sofa", "0.000", "0.000", "0", "1"]
    row = cells.index("table")
    assert cells[row : row + 5] == ["table", "0.500", "1.000", "1", "2"]
    row = cells.index("mean")
    assert cells[row : row + 2] == ["mean", "0.500"]
    assert "objects' candidates only (the thesis's measure): 1.000" in page


def test_the_wrong_nodes_are_named_on_what_they_are_escaped(tmp_path):
    fig = {"nodes": 3, "correct_nodes": 1, "wrong_nodes": 2, "wrong": ["table on none", "mug on <cup>"]}
    page = html_report(tmp_path, SUMMARY | {"spm_figures": fig})
    assert "Wrong nodes, named on what they are: table on none, mug on &lt;cup&gt;." in page
    assert "Wrong nodes" not in html_report(tmp_path, SUMMARY | {"spm_figures": fig | {"wrong": []}})


def test_the_apf_figure_peaks_at_the_lone_candidate_and_draws_the_scanpath():
    from apes_eval.mission_report import BasePointRecord, apf_figure
    from apes_eval.stitching import EquirectMosaic

    mosaic = EquirectMosaic((-60.0, 60.0), (-30.0, 30.0), 0.5)
    rec = BasePointRecord(0, mosaic, start=(0.0, 0.0))
    rec.seen[7] = (np.radians(30.0), np.radians(10.0), np.radians(5.0), 0.01)
    img = apf_figure(mosaic, rec)
    assert img.shape == (mosaic.height, mosaic.width, 3)
    # jet: red where phi peaks, blue far away (blended half over the black panorama)
    x, y = (int(round(c)) for c in mosaic.direction_to_mosaic_px(np.radians(30.0), np.radians(10.0)))
    r, g, b = (int(c) for c in img[y, x])
    assert r > 50 and g < 20 and b < 20  # jet's top: dark red
    fx, fy = (int(round(c)) for c in mosaic.direction_to_mosaic_px(np.radians(-40.0), np.radians(-20.0)))
    r, g, b = (int(c) for c in img[fy, fx])
    assert b > 50 and r < 20 and g < 20  # jet's bottom: dark blue
    rec.fixations.append((np.radians(30.0), np.radians(10.0)))
    rec.sources.append("apf")
    with_path = apf_figure(mosaic, rec)
    cx, cy = (int(round(c)) for c in mosaic.direction_to_mosaic_px(np.radians(15.0), np.radians(5.0)))
    column = with_path[cy - 4 : cy + 5, cx].min(axis=1)  # the arc passes within 2 deg of (15, 5) deg
    assert column.max() > 200 and img[cy - 4 : cy + 5, cx].min(axis=1).max() < 200  # white: the scanpath


def test_fig_3_7_pairs_each_merge_with_the_place_models_before_and_after_and_draws_its_matches():
    from apes_eval.mission_report import MATCH_BGR, merge_figure, merge_records
    from apes_eval.stitching import EquirectMosaic

    def graph(pans_deg, labels):
        n = len(labels)
        dirs = [[np.radians(p), 0.0] for p in pans_deg]
        return SceneGraph(dirs, labels, [1] * n, [Counter({lab: 1}) for lab in labels], [0.9] * n)

    ssm0, ssm1 = graph([0, 20], ["cup", "book"]), graph([-10, 10, 30], ["cup", "book", "mug"])
    spm1, spm2 = ssm0, graph([0, 20, 40], ["cup", "book", "mug"])
    # base point 0 opened the place (no matches); base point 1 matched its nodes 0 and 1 and added node 2
    merges = merge_records({0: ssm0, 1: ssm1}, {1: spm1, 2: spm2}, [(0, [], [0, 1]), (1, [0, 1], [0, 1, 2])])
    assert [(m["base_point"], m["pairs"]) for m in merges] == [(0, []), (1, [(0, 0), (1, 1)])]
    assert merges[1]["spm"] is spm2
    assert merge_records({1: ssm1}, {}, [(1, [0], [0, 1, 2])]) == []  # a merge without its graphs is left out
    mosaic = EquirectMosaic((-60.0, 60.0), (-30.0, 30.0), 0.5)
    img = merge_figure(mosaic, ssm1, mosaic, spm2, merges[1]["pairs"])
    assert img.shape == (2 * mosaic.height + 12, mosaic.width, 3)
    rgb = np.array(MATCH_BGR[::-1])
    line = np.all(np.abs(img.astype(int) - rgb) < 40, axis=2)
    rows = np.flatnonzero(line.any(axis=1))
    # the match lines cross the gap between the SSM's panel (top) and the place model's (bottom)
    assert rows.min() < mosaic.height and rows.max() > mosaic.height + 12
    assert line[mosaic.height : mosaic.height + 12].any()


def test_the_learning_section_shows_each_class_learned_with_its_crops(tmp_path):
    from object_recognition.unknown_store import UnknownStore

    assert "did not run" in html_report(tmp_path, SUMMARY)
    store = UnknownStore(tmp_path / "unknown", threshold=0.5, min_size=3)
    for i in range(3):
        store.add(np.full((8, 8, 3), 200, np.uint8), np.eye(4)[0] + 0.01 * i, f"c{i}")
    report = {"members": 3, "old_drop": 0.01, "new_recall": 0.9}
    (tmp_path / "learning").mkdir()
    lines = [{"cluster": 0, "name": "new_object_1", "accepted": True, "bundle": "b", "report": report}]
    (tmp_path / "learning" / "ledger.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    page = html_report(tmp_path, SUMMARY)
    parser = Images()
    parser.feed(page)
    assert "learning_new_object_1.png" in parser.src and (tmp_path / "learning_new_object_1.png").is_file()
    row = parser.cells.index("new_object_1")
    assert parser.cells[row : row + 5] == ["new_object_1", "3", "served", "0.010", "0.900"]
    assert "measured: class learned" not in page  # the summary has no measured figure of it
    measured = {"new_object_1": {"majority": "sofa", "precision": 0.75, "named": 4}}
    summary = json.loads(json.dumps(SUMMARY))
    recognition = {"per_class": {}, "mean_recall": 0.0, "objects": 0, "mean_precision": None, "unknown_precision": None}
    summary["spm_figures"] = {"recognition": recognition | {"learned": measured}}
    page = html_report(tmp_path, summary)
    parser = Images()
    parser.feed(page)
    row = parser.cells.index("measured: class learned")
    assert parser.cells[row + 4 : row + 8] == ["new_object_1", "sofa", "0.750", "4"]


@pytest.mark.parametrize(
    "text, message",
    [("[]", "a JSON list, not an object"), ('{"scene": 3}', "a field of the wrong kind"), ("{x", "not a mission")],
)
def test_a_summary_that_is_no_mission_summary_is_a_one_line_error_and_writes_nothing(tmp_path, text, message):
    (tmp_path / "summary.json").write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        write_html_report(tmp_path)
    assert "\n" not in str(err.value) and not (tmp_path / "report.html").exists()
