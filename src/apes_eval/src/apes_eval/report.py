"""The mission report: one HTML page over the figures a mission wrote (apes_eval.mission_report), with tables in
the form of the thesis's beside its numbers. Pure Python: the page links the PNGs of its own folder, so the folder
can be copied or served as it is.

Sections: the mission (scene, base points, time, outputs); the exploration figures per base point and the time of
each stage; object discovery at the fixations against Table 2.1; per base point the panorama with the scanpath
against the shortest path through the same fixations (Figs. 2.6-2.7) and the APF surface (Fig. 2.3); the place model
drawn over the first base point's panorama (Figs. 3.7-3.9) with its labels, against ground truth beside the thesis's
Tables 3.3/3.4, and recognition beside Table 3.2; Table 4.1 beside the classes the mission's learner learned.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import cv2

from apes_common.files import write_atomic

# The thesis's own figures the report sets beside the mission's (chapter 2 and 3).
THESIS = {
    "objects_found": "most objects of the scene within 49 movements (Fig. 2.7)",
    "spm_nodes": 81,
    "spm_correct": 61,
    "recognition_mean_precision": 0.56,
    # the laboratory SPMs of ch. 3.4 (Tables 3.3/3.4 and the text): nodes, correct, wrong, unknown
    "spm_untracked": (100, 62, 16, 22),
    "spm_tracked": (81, 61, 7, 19),
    # Table 2.1: [15] at 50 and 200 candidates per frame (an external video), the thesis (self-generated)
    "discovery": {"[15], 50": (50, 0.2, 0.1), "[15], 200": (200, 0.55, 0.1), "thesis": (21, 0.53, 0.36)},
    # Table 4.1: recognition precision of two classes learned with and without supervision
    "learning": {"supervised": (0.76, 0.89), "unsupervised": (0.76, 0.85)},
}

STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 1400px; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
img { max-width: 100%; border: 1px solid #ccc; }
.note { color: #555; }
"""


def _table(rows: list[tuple], header: tuple) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {v}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return ", ".join(str(v) for v in value)
    return str(value)


def _image(folder: Path, name: str, caption: str) -> str:
    if not (folder / name).is_file():
        return f'<p class="note">({html.escape(name)} was not written)</p>'
    src, text = html.escape(name), html.escape(caption)
    return f'<figure><img src="{src}" alt="{text}"><figcaption>{text}</figcaption></figure>'


def html_report(folder: str | Path, summary: dict) -> str:
    """The page for a mission's output folder and its summary (mission_report.write_report's)."""
    folder = Path(folder)
    scene = summary.get("scene", "?")
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>APES mission: {html.escape(scene)}</title>"]
    parts.append(f"<style>{STYLE}</style></head><body><h1>APES mission: {html.escape(scene)}</h1>")
    bps = summary.get("base_points", [])
    mission = [
        ("scene", scene),
        ("base points", [b["base_point"] for b in bps]),
        ("wall time, s", summary.get("wall_s", "")),
        ("camera frames", summary.get("frames", "")),
    ]
    if summary.get("errors"):
        mission.append(("errors", "; ".join(summary["errors"])))
    parts.append(_table(mission, ("mission", "")))

    parts.append("<h2>Visual exploration</h2>")
    rows = [
        (
            b["base_point"],
            b["movements"],
            b["path_ratio"],
            b["objects_found"],
            b["objects"],
            b["candidates_per_fixation"],
            b["labelled_fixations"],
        )
        for b in bps
    ]
    header = (
        "base point",
        "movements",
        "path ratio (scanpath / shortest)",
        "objects found",
        "objects in the field",
        "candidates per fixation",
        "labelled fixations",
    )
    parts.append(_table(rows, header))
    parts.append(f'<p class="note">Thesis: {html.escape(THESIS["objects_found"])}.</p>')
    stages = ("move", "explore", "label", "merge")
    timed = [b for b in bps if b.get("times_s")]
    if timed:
        rows = [(b["base_point"], *(b["times_s"].get(k, "") for k in stages)) for b in timed]
        parts.append(_table(rows, ("base point", *(f"{k}, s" for k in stages))))
        parts.append(
            '<p class="note">Wall-clock time of each stage: moving the base, the exploration (second looks '
            "included), the last labels after it, the merge into the place model. Thesis: about 3 s per "
            "recognition query, 0.037 s per object for an SSM, 0.189 s to match two 40-node graphs.</p>"
        )
    fig = summary.get("spm_figures") or {}
    disc = fig.get("discovery")
    if disc:
        parts.append("<h3>Object discovery at the fixations (Table 2.1)</h3>")
        ours = (f"{disc['candidates_per_frame']:.1f}", disc["recall"], disc["precision"])
        columns = [*THESIS["discovery"].items(), ("this mission", ours)]
        rows = [
            ("video", "external", "external", "self-generated", "self-generated"),
            ("visual exploration", "no", "no", "yes", "yes"),
            *(
                (name, *(c[1][i] for c in columns))
                for i, name in enumerate(("object candidates / frame", "recall", "precision"))
            ),
        ]
        parts.append(_table(rows, ("", *(c[0] for c in columns))))
        parts.append(
            f'<p class="note">This mission: the candidates at its {disc["frames"]} explored fixations (second looks '
            "left out), each scored as ./apes eval discovery scores a frame: an object is in view when it covers "
            "0.5 % of the image, a candidate hits it with IoU >= 0.5 (walls, floor and ceiling count), per-frame "
            f"means; pooled over all candidates the precision is {_fmt(disc.get('precision_pooled', ''))}.</p>"
        )
    for b in bps:
        k = b["base_point"]
        parts.append(f"<h3>Base point {k}</h3>")
        caption = (
            f"Base point {k}: the stitched views, the scanpath (blue) and the shortest path through the same "
            "fixations (red)"
        )
        parts.append(_image(folder, f"panorama_scanpath_b{k}.png", caption))
        if (folder / f"apf_b{k}.png").is_file():
            caption = (
                f"Base point {k}: the APF of every candidate its fixations saw, before inhibition (Fig. 2.3a), "
                "over the panorama, and the scanpath (white)"
            )
            parts.append(_image(folder, f"apf_b{k}.png", caption))
        if b.get("labels"):
            parts.append(_table(sorted(b["labels"].items()), ("label at the fixations", "candidates")))
        if b.get("missed"):
            parts.append(
                f'<p class="note">Not fixated (within the inhibition radius): {html.escape(_fmt(b["missed"]))}</p>'
            )

    spm = summary.get("spm")
    parts.append("<h2>Semantic place model</h2>")
    if spm:
        caption = (
            f"The place model of {scene} over the first base point's panorama: nodes coloured by label, edges white"
        )
        parts.append(_image(folder, "spm_panorama.png", caption))
        rows = [
            ("nodes", spm["nodes"], THESIS["spm_nodes"]),
            ("edges", spm["edges"], ""),
            ("labelled other than unknown", sum(v for k, v in spm["labels"].items() if k != "unknown"), ""),
            ("correct (thesis, by inspection)", "see ./apes eval spm", THESIS["spm_correct"]),
        ]
        parts.append(_table(rows, ("place model", "this mission", "thesis (laboratory, Fig. 3.9)")))
        parts.append(_table(sorted(spm["labels"].items()), ("label", "nodes")))
    for m in summary.get("merges") or []:
        if m["base_point"] == (bps[0]["base_point"] if bps else None):
            continue  # the first base point's SSM is the place model's start: nothing matched
        caption = (
            f"Base point {m['base_point']} merged (Fig. 3.7): its scene model over its panorama (top), the place "
            f"model over the first base point's (bottom), {m['matches']} of its {m['ssm_nodes']} nodes matched (lines)"
        )
        parts.append(_image(folder, f"merge_b{m['base_point']}.png", caption))
    else:
        parts.append('<p class="note">No place model was merged in this mission.</p>')
    if fig:
        parts.append("<h3>Against ground truth (Tables 3.3 and 3.4)</h3>")
        rows = []
        for name, prefix, thesis in (
            ("with label tracking", "", THESIS["spm_tracked"]),
            ("without label tracking", "untracked_", THESIS["spm_untracked"]),
        ):
            rows.append(
                (
                    name,
                    fig.get(prefix + "nodes", ""),
                    fig.get(prefix + "correct_nodes", ""),
                    fig.get(prefix + "wrong_nodes", ""),
                    fig.get(prefix + "unknown_nodes", ""),
                    fig.get(prefix + "label_accuracy", ""),
                    fig.get(prefix + "duplicate_rate", ""),
                    fig.get(prefix + "match_precision", ""),
                    fig.get(prefix + "coverage", ""),
                    " / ".join(str(x) for x in thesis),
                )
            )
        header = (
            "SPM",
            "nodes",
            "correct",
            "wrong",
            "unknown",
            "label accuracy",
            "duplicates",
            "match precision",
            "coverage",
            "thesis: nodes / correct / wrong / unknown",
        )
        parts.append(_table(rows, header))
        if fig.get("wrong"):
            wrong = ", ".join(html.escape(str(w)) for w in fig["wrong"])
            parts.append(f'<p class="note">Wrong nodes, named on what they are: {wrong}.</p>')
        rec = fig.get("recognition") or {}
        if rec:
            parts.append("<h3>Recognition of the candidates at the fixations (Table 3.2)</h3>")
            # Every label given counts (precision_all_labels): a class named where it does not occur, or on a
            # wall, has a row of its own and counts against its precision.
            every = rec.get("per_class_all_labels") or {}
            names = sorted(set(rec["per_class"]) | set(every))
            rows = []
            for k in names:
                v = rec["per_class"].get(k, {"recall": 0.0, "support": 0})
                given = every.get(k)
                rows.append(
                    (k, given["precision"] if given else "-", v["recall"], v["support"], given["given"] if given else 0)
                )
            rows.append(("mean", rec.get("precision_all_labels", "-"), rec["mean_recall"], rec["objects"], "-"))
            parts.append(_table(rows, ("class", "precision (every label)", "recall", "candidates", "labels given")))
            parts.append(
                f'<p class="note">Thesis: mean precision {THESIS["recognition_mean_precision"]} over 957 candidates '
                f"of 8 classes. Precision over the objects' candidates only (the thesis's measure): "
                f"{_fmt(rec['mean_precision'])}. Candidates on no object labelled unknown: "
                f"{_fmt(rec['unknown_precision'])}.</p>"
            )
    parts.append("<h2>Learning new classes (Table 4.1)</h2>")
    rows = [(k, *v) for k, v in THESIS["learning"].items()]
    parts.append(_table(rows, ("thesis: learning", "window", "robot")))
    parts.append(_learning_section(folder, ((fig.get("recognition") or {}).get("learned")) or {}))
    outputs = summary.get("outputs", [])
    if outputs:
        links = " ".join(f'<a href="{html.escape(o)}">{html.escape(o)}</a>' for o in outputs)
        parts.append(f"<h2>Files</h2><p>{links}</p>")
    parts.append("</body></html>\n")
    return "".join(parts)


def _learning_section(folder: Path, measured: dict) -> str:
    """The classes the mission's learner learned or refused (folder/learning/ledger.jsonl, demo learning:=true) with a
    montage of each one's crops (folder/unknown, written as learning_<name>.png), and measured: each learned class's
    precision on the mission's later views (MissionScorer.learned, from the simulator's ground truth), Table 4.1's
    figure; a note when the learner did not run."""
    from object_recognition.learning import read_ledger

    entries = read_ledger(folder / "learning")
    if not entries:
        return (
            '<p class="note">The learner did not run in this mission (learning:=true runs it; ./apes eval learning '
            "measures this table: docs/learning.md).</p>"
        )
    rows = [
        (e["name"], e["report"]["members"], "served" if e["accepted"] else "refused", e["report"]["old_drop"],
         e["report"]["new_recall"])
        for e in entries
    ]  # fmt: skip
    out = [_table(rows, ("class learned", "crops", "", "old classes' accuracy drop", "held-out recall"))]
    if measured:
        rows = [(k, m["majority"], m["precision"], m["named"]) for k, m in sorted(measured.items())]
        out.append(_table(rows, ("measured: class learned", "what it names most (truth)", "precision", "named")))
        out.append(
            '<p class="note">Measured on the candidates each learned class named after it was learned in this '
            "mission, against the simulator's ground truth ((none): no object). ./apes eval learning measures "
            "the same classes learned from labels beside them (docs/learning.md).</p>"
        )
    try:
        from object_recognition.unknown_store import UnknownStore, montage

        store = UnknownStore.existing(folder / "unknown")
        for e in entries:
            ok, png = cv2.imencode(".png", cv2.cvtColor(montage(store.members(int(e["cluster"]))), cv2.COLOR_RGB2BGR))
            if ok:
                write_atomic(folder / f"learning_{e['name']}.png", png.tobytes())
                out.append(_image(folder, f"learning_{e['name']}.png", f"{e['name']}: its cluster's crops"))
    except (ValueError, OSError, IndexError):  # no store beside the ledger: the table alone
        pass
    return "".join(out)


def write_html_report(folder: str | Path, summary: dict | None = None) -> Path:
    """Write folder/report.html for the mission in folder (summary: its summary.json when None), atomically."""
    folder = Path(folder)
    if summary is None:
        path = folder / "summary.json"
        if not path.is_file():
            raise FileNotFoundError(f"no mission summary at {path}")
        try:
            summary = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError) as err:
            raise ValueError(f"{path}: not a mission summary ({str(err).splitlines()[0]})") from None
        if not isinstance(summary, dict):
            raise ValueError(f"{path}: not a mission summary (a JSON {type(summary).__name__}, not an object)")
        try:
            page = html_report(folder, summary)
        except (TypeError, AttributeError, KeyError, IndexError, ValueError) as err:  # a field of the wrong kind
            raise ValueError(f"{path}: not a mission summary (a field of the wrong kind: {err!r})") from None
        return write_atomic(folder / "report.html", page)
    return write_atomic(folder / "report.html", html_report(folder, summary))


def write_place_report(folder: str | Path, place: str, graph) -> Path:
    """Write folder/spm.png (the place model on the viewing sphere, pan and tilt over +-180 x +-90 deg, no camera
    views, at the panoramas' resolution) and folder/report.html with its nodes, for a place read from the
    database."""
    import math

    from apes_eval.mission_report import spm_figure
    from apes_eval.stitching import EquirectMosaic, save_rgb

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pans = [math.degrees(p) for p in graph.pan] or [0.0]
    tilts = [math.degrees(t) for t in graph.tilt] or [0.0]
    margin = 20.0
    pan_range = (max(-180.0, min(pans) - margin), min(180.0, max(pans) + margin))
    tilt_range = (max(-90.0, min(tilts) - margin), min(90.0, max(tilts) + margin))
    save_rgb(folder / "spm.png", spm_figure(EquirectMosaic(pan_range, tilt_range), graph))
    rows = [
        (
            k,
            str(graph.labels[k]),
            math.degrees(graph.pan[k]),
            math.degrees(graph.tilt[k]),
            float(graph.ranges[k]) if math.isfinite(graph.ranges[k]) else "-",
            int(graph.counts[k]),
        )
        for k in range(len(graph))
    ]
    page = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>APES place: {html.escape(place)}</title>",
        f"<style>{STYLE}</style></head><body><h1>APES place: {html.escape(place)}</h1>",
        _image(folder, "spm.png", f"The place model of {place} on the viewing sphere (pan left, tilt up)"),
        _table(rows, ("node", "label", "pan, deg", "tilt, deg", "range, m", "observations")),
        f'<p class="note">{len(graph)} nodes, {len(graph.edges)} edges; thesis laboratory: '
        f"{THESIS['spm_nodes']} nodes, {THESIS['spm_correct']} correct.</p>",
        "</body></html>\n",
    ]
    return write_atomic(folder / "report.html", "".join(page))
