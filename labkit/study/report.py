"""The study report: one HTML page that opens offline, figures embedded as base64 PNG.

The page holds, computed from the study's own data, the tables of the thesis's chapters 3-8
(Table 3.4 G_s; gradation and USCS class; Tables 4.1-4.3 shape; Table 5.1 repose; the clumps;
Tables 7.2/7.3 angle against friction; Tables 8.2/8.3 calibrated friction), the model against
the measurement and the diagnosis; published values (the study's ``reference`` folder) beside
ours; and every task that failed or was skipped, with its reason, at the top.

The page has no script and loads nothing from the network: every figure is a ``data:`` URI.

Data contract
-------------
The report reads the ``data`` of each task (see :mod:`labkit.study.steps`, which builds them):

``sieve``: ``samples`` [{grading, sample, d10_mm, d30_mm, d50_mm, d60_mm, cu, cc,
fines_percent, uscs_symbol, uscs_name, mass_balance_percent, warnings, curve{size_mm,
percent_finer}}]; ``gs``: {sample, gs_20c, trials, spread_percent, accepted, warnings};
``shape``: ``ranges`` [{sieve_range, n, roundness_mean, roundness_ci95, sphericity_mean,
sphericity_ci95, regularity_mean, warnings}], ``grains`` {sieve_range: [[R, S], ...]};
``repose``: ``photos`` [{image, grading, left_deg, right_deg, mean_deg, height_mm}],
``gradings`` [{grading, n, mean_deg, sd_deg}]; ``clumps``: ``templates`` [{template, balls,
iou, roundness, sphericity, grain_roundness, grain_sphericity}]; ``calibrate``: ``gradings``
[{grading, lab_deg, value, uncertainty, curve [{value, mean_deg, spread_deg}]}],
``parameter``; ``validate``: ``rows`` [{sand, grading, measured_deg, measured_sd_deg,
predicted_deg, spread_deg, residual_deg, flag}], ``rmse_deg, mae_deg, bias_deg``;
``diagnose``: ``verdict``, ``candidates`` [{effect, strength, low, high,
explained_fraction, score, identifiability, confusable_with}], ``notes``.
Any step's ``figures`` [{path, caption}] (paths relative to the output folder) are embedded.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from labkit.fileio import write_text  # noqa: E402

__all__ = ["build_report", "partial_failures", "read_reference", "SIEVE_RANGES"]

#: The thesis's three sieve ranges of the shape tables (Tables 4.1-4.3).
SIEVE_RANGES = ("No.10-No.16", "No.16-No.40", "No.40-No.70")

_GRADING_NAME = {"uniform": "uniform (No.16-40)", "well": "mixed, thesis's \"well graded\""}

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:72em;
color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.6em;margin-bottom:.2em} h2{border-bottom:1px solid #ccc;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.ok{background:#e7f5e7} .cached{background:#eef3fb} .failed{background:#fbe3e3;font-weight:600}
.skipped{background:#fff4d6} .notgiven{background:#f6f6f6;color:#777}
.fail-box{border:2px solid #c33;background:#fdf1f1;padding:.6em 1em;margin:1em 0}
figure{display:inline-block;margin:.5em 1em .5em 0;vertical-align:top}
figure img{max-width:100%;border:1px solid #ddd} figcaption{font-size:.85em;color:#555}
.meta{color:#555;font-size:.9em} .note{color:#555;font-size:.9em}
"""


# ----------------------------------------------------------------------------- helpers
def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _num(x, nd=2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "&ndash;"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        text = f"{x:.{nd}f}" if isinstance(x, float) or nd else str(x)
        # no "-0.000": a difference that rounds to zero is zero
        return text[1:] if text.startswith("-") and float(text) == 0 else text
    return _e(x)


def partial_failures(tasks) -> list[str]:
    """What failed inside tasks that completed: photos that could not be read, gradings the
    DEM could not pour, rows the validation left out."""
    out = []
    for t in tasks:
        d = t.get("data") or {}
        if t["status"] not in ("done", "cached"):
            continue
        for f in d.get("failures", []) or []:
            out.append(f"{t['step']} / {t['target']}: {f.get('file')}: {f.get('error')}")
        for g in d.get("gradings", []) or []:
            if g.get("status") == "failed":
                out.append(f"{t['step']} / {t['target']} {g.get('grading')}: "
                           f"{g.get('note', '')}")
        for n in d.get("notes", []) or []:
            if t["step"] == "validate" and n.startswith("left out"):
                out.append(f"validate: {n}")
        for r in d.get("substituted_runs", []) or []:
            out.append(f"{t['step']}: run replaced by another seed: {r}")
    return out


def _table(header, rows, left=1) -> str:
    """An HTML table; the first ``left`` columns are left aligned (names)."""
    th = "".join(f'<th class="l">{_e(h)}</th>' if i < left else f"<th>{_e(h)}</th>"
                 for i, h in enumerate(header))
    body = []
    for r in rows:
        cells = "".join(f'<td class="l">{c}</td>' if i < left else f"<td>{c}</td>"
                        for i, c in enumerate(r))
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{th}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _fig_html(fig, caption: str) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return (f'<figure><img alt="{_e(caption)}" src="{_png_uri(buf.getvalue())}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _file_figures(data, out: Path) -> str:
    parts = []
    for f in (data or {}).get("figures", []) or []:
        p = out / f["path"]
        if p.suffix.lower() == ".png" and p.is_file():
            parts.append(f'<figure><img alt="{_e(f.get("caption", p.name))}" '
                         f'src="{_png_uri(p.read_bytes())}">'
                         f'<figcaption>{_e(f.get("caption", p.name))}</figcaption></figure>')
    return "".join(parts)


def read_reference(folder) -> dict:
    """Published values (the thesis reference set) as DataFrames, by file stem.

    Missing folder or files give an empty dict / missing keys: the report then shows ours
    alone.
    """
    out = {}
    if folder is None:
        return out
    folder = Path(folder)
    for name in ("specific_gravity", "shape_parameters", "repose_lab", "repose_pfc2d_clumps",
                 "calibrated_friction_pfc2d", "clumps_thesis"):
        p = folder / f"{name}.csv"
        if p.is_file():
            out[name] = pd.read_csv(p)
    return out


def _ref_value(ref, name, value_col, **match):
    df = ref.get(name)
    if df is None:
        return None
    m = pd.Series(True, index=df.index)
    for k, v in match.items():
        if k not in df.columns:
            return None
        m &= df[k].astype(str) == str(v)
    hit = df.loc[m, value_col]
    return float(hit.iloc[0]) if len(hit) else None


# ----------------------------------------------------------------------------- sections
def _status_section(tasks, sands, steps) -> str:
    cls = {"done": "ok", "cached": "cached", "failed": "failed", "skipped": "skipped",
           "not given": "notgiven"}
    by = {(t["step"], t["target"]): t for t in tasks}
    def cell(t):
        label = t["status"] + (f" {t['seconds']:.0f} s" if t["status"] == "done" else "")
        return (f'<span class="{cls[t["status"]]}" title="{_e(t.get("error") or "")}">'
                f"{_e(label)}</span>")

    body = []
    for st in steps:
        if (st, "study") in by:  # a study-wide step: one cell across the sands
            cells = (f'<td colspan="{max(len(sands), 1)}" style="text-align:center">'
                     f"{cell(by[(st, 'study')])} (whole study)</td>")
        else:
            cells = "".join(f"<td>{cell(by[(st, s)]) if (st, s) in by else ''}</td>"
                            for s in sands)
        body.append(f'<tr><td class="l">{_e(st)}</td>{cells}</tr>')
    head = "".join(f"<th>{_e(s)}</th>" for s in sands)
    grid = (f'<table><thead><tr><th class="l">step</th>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table>")
    bad = [t for t in tasks if t["status"] in ("failed", "skipped")]
    part = partial_failures(tasks)
    box = ""
    if bad or part:
        items = "".join(f"<li><b>{_e(t['step'])} / {_e(t['target'])}</b> ({_e(t['status'])}): "
                        f"{_e(t.get('error') or '')}</li>" for t in bad)
        items += "".join(f"<li>{_e(p)}</li>" for p in part)
        head = (f"{len(bad)} task(s) did not complete" if bad
                else "Every task completed, with these parts failed")
        box = (f'<div class="fail-box" id="failures"><b>{head}.</b> The rest of the study is '
               f"reported below.<ul>{items}</ul></div>")
    return f'<h2 id="status">Run status</h2>{box}{grid}'


def _gs_section(res, ref, out) -> str:
    rows, names, ours, theirs = [], [], [], []
    for sand, d in res.items():
        pub = _ref_value(ref, "specific_gravity", "specific_gravity", sand=sand)
        g = d.get("gs_20c")
        diff = None if pub is None or g is None else g - pub
        rows.append([_e(sand), _num(g, 3), _num(d.get("trials"), 0),
                     _num(d.get("spread_percent"), 2), _num(d.get("accepted")),
                     _num(pub, 2), _num(diff, 3), _e("; ".join(d.get("warnings") or []))])
        names.append(sand)
        ours.append(g if g is not None else float("nan"))
        theirs.append(pub if pub is not None else float("nan"))
    if not rows:
        return ""
    fig, ax = plt.subplots(figsize=(5.5, 3))
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], ours, width=0.4, label="this study")
    ax.bar([i + 0.2 for i in x], theirs, width=0.4, label="thesis Table 3.4")
    ax.set_xticks(list(x), names)
    ax.set_ylim(2.4, 2.95)
    ax.set_ylabel("G_s at 20 C")
    ax.legend(fontsize=8)
    return ("<h2 id=\"gs\">Specific gravity (thesis Table 3.4)</h2>"
            + _table(["sand", "G_s (20 C)", "trials", "spread %", "within 2 %", "thesis",
                      "ours - thesis", "warnings"], rows)
            + _fig_html(fig, "G_s of each sand, this study against thesis Table 3.4")
            + "".join(_file_figures(d, out) for d in res.values()))


def _sieve_section(res, out) -> str:
    rows = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for sand, d in res.items():
        for s in d.get("samples", []):
            rows.append([_e(sand), _e(_GRADING_NAME.get(s.get("grading"), s.get("grading"))),
                         _num(s.get("d10_mm"), 3), _num(s.get("d30_mm"), 3),
                         _num(s.get("d50_mm"), 3), _num(s.get("d60_mm"), 3),
                         _num(s.get("cu"), 2), _num(s.get("cc"), 2),
                         _num(s.get("fines_percent"), 1), _e(s.get("uscs_symbol") or ""),
                         _e(s.get("uscs_name") or ""),
                         _num(s.get("sieving_loss_percent"), 2),
                         _e("; ".join(s.get("warnings") or []))])
            c = s.get("curve") or {}
            if c.get("size_mm"):
                ls = "-" if s.get("grading") == "uniform" else "--"
                ax.semilogx(c["size_mm"], c["percent_finer"], ls, marker="o", ms=3,
                            label=f"{sand} {s.get('grading')}")
    if not rows:
        plt.close(fig)
        return ""
    ax.invert_xaxis()
    ax.set_xlabel("sieve opening (mm)")
    ax.set_ylabel("percent finer (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return ("<h2 id=\"sieve\">Gradation and USCS class (thesis sec. 3.4, ASTM D2487)</h2>"
            "<p class=\"note\">The class is computed from the curve; the thesis calls its mix "
            "\"well graded\".</p>"
            + _table(["sand", "grading", "D10 mm", "D30 mm", "D50 mm", "D60 mm", "Cu", "Cc",
                      "fines %", "USCS", "name", "sieving loss %", "warnings"], rows, left=2)
            + _fig_html(fig, "Gradation curves of every sand (solid: uniform, dashed: mix)"))


def _shape_section(res, ref, out) -> str:
    parts = []
    table_no = {"No.10-No.16": "4.1", "No.16-No.40": "4.2", "No.40-No.70": "4.3"}
    ranges = sorted({r["sieve_range"] for d in res.values() for r in d.get("ranges", [])},
                    key=lambda s: (SIEVE_RANGES.index(s) if s in SIEVE_RANGES else 9, s))
    for rng in ranges:
        rows = []
        for sand, d in res.items():
            for r in d.get("ranges", []):
                if r["sieve_range"] != rng:
                    continue
                pr = _ref_value(ref, "shape_parameters", "roundness", sand=sand, sieve_range=rng)
                ps = _ref_value(ref, "shape_parameters", "sphericity", sand=sand,
                                sieve_range=rng)
                pg = _ref_value(ref, "shape_parameters", "regularity", sand=sand,
                                sieve_range=rng)
                rows.append([_e(sand), _num(r.get("n"), 0),
                             _num(r.get("roundness_mean")) + " &plusmn; "
                             + _num(r.get("roundness_ci95")),
                             _num(r.get("sphericity_mean")) + " &plusmn; "
                             + _num(r.get("sphericity_ci95")),
                             _num(r.get("regularity_mean")), _num(pr), _num(ps), _num(pg),
                             _e("; ".join(r.get("warnings") or []))])
        t = table_no.get(rng, "")
        parts.append(f"<h3>{_e(rng)}" + (f" (thesis Table {t})" if t else "") + "</h3>"
                     + _table(["sand", "grains", "roundness (95 % CI)", "sphericity (95 % CI)",
                               "regularity", "thesis R", "thesis S", "thesis regularity",
                               "warnings"], rows))
    if not parts:
        return ""
    # The chart view: our sample means against the thesis's chart readings.
    fig, ax = plt.subplots(figsize=(6, 4.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (sand, d) in enumerate(res.items()):
        c = colors[i % len(colors)]
        for r in d.get("ranges", []):
            pts = (d.get("grains") or {}).get(r["sieve_range"]) or []
            if pts:
                ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=6, color=c, alpha=0.25)
            ax.scatter(r.get("roundness_mean"), r.get("sphericity_mean"), color=c, marker="o",
                       s=40, edgecolor="k")
            pr = _ref_value(ref, "shape_parameters", "roundness", sand=sand,
                            sieve_range=r["sieve_range"])
            ps = _ref_value(ref, "shape_parameters", "sphericity", sand=sand,
                            sieve_range=r["sieve_range"])
            if pr is not None:
                ax.scatter(pr, ps, color=c, marker="x", s=40)
        ax.scatter([], [], color=c, label=sand)
    ax.set_xlim(0, 1)
    ax.set_ylim(0.2, 1)
    ax.set_xlabel("roundness R")
    ax.set_ylabel("sphericity S")
    ax.set_xticks([0.1, 0.3, 0.5, 0.7, 0.9])
    ax.set_yticks([0.3, 0.5, 0.7, 0.9])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig_html = _fig_html(fig, "Grains (dots), sample means (circles) and thesis chart "
                              "readings (crosses) on the Krumbein-Sloss axes")
    return ("<h2 id=\"shape\">Grain shape (thesis Tables 4.1-4.3)</h2>"
            "<p class=\"note\">Measured by computational geometry on the photos; the chart's "
            "sphericity was defined in 3D, so S and chart values differ systematically.</p>"
            + "".join(parts) + fig_html
            + "".join(_file_figures(d, out) for d in res.values()))


def _repose_section(res, ref, meas, out) -> str:
    rows = []
    for sand, d in res.items():
        for g in d.get("gradings", []):
            lab = _ref_value(ref, "repose_lab", "repose_deg", sand=sand, grading=g["grading"])
            table = None
            if meas is not None and len(meas):
                m = meas[(meas["sand"] == sand) & (meas["grading"] == g["grading"])]
                table = float(m["repose_deg"].iloc[0]) if len(m) else None
            diff = None if table is None or g.get("mean_deg") is None \
                else g["mean_deg"] - table
            rows.append([_e(sand), _e(_GRADING_NAME.get(g["grading"], g["grading"])),
                         _num(g.get("n"), 0), _num(g.get("left_deg"), 1),
                         _num(g.get("right_deg"), 1), _num(g.get("mean_deg"), 1),
                         _num(g.get("sd_deg"), 2), _num(table, 1), _num(lab, 1),
                         _num(diff, 1)])
    photo_rows = []
    for sand, d in res.items():
        for p in d.get("photos", []):
            photo_rows.append([_e(sand), _e(p.get("image")), _e(p.get("grading", "")),
                               _num(p.get("left_deg"), 1), _num(p.get("right_deg"), 1),
                               _num(p.get("mean_deg"), 1), _num(p.get("height_mm"), 1),
                               _num(p.get("left_right_diff_deg"), 1)])
    if not rows and not photo_rows:
        return ""
    return ("<h2 id=\"repose\">Angle of repose from the pile photos (thesis Table 5.1)</h2>"
            + _table(["sand", "grading", "photos", "left deg", "right deg", "mean deg",
                      "sd deg", "measurement table", "thesis Table 5.1", "photos - table"],
                     rows, left=2)
            + "<details><summary>Every photo</summary>"
            + _table(["sand", "image", "grading", "left deg", "right deg", "mean deg",
                      "height mm", "|left-right| deg"], photo_rows, left=3)
            + "</details>" + "".join(_file_figures(d, out) for d in res.values()))


def _clumps_section(res, out) -> str:
    rows = []
    for sand, d in res.items():
        for t in d.get("templates", []):
            rows.append([_e(sand), _e(t.get("template")), _num(t.get("balls"), 0),
                         _num(t.get("iou"), 3), _num(t.get("grain_roundness")),
                         _num(t.get("roundness")), _num(t.get("grain_sphericity")),
                         _num(t.get("sphericity"))])
    if not rows:
        return ""
    return ("<h2 id=\"clumps\">Clumps from the measured grains (thesis sec. 7.2)</h2>"
            + _table(["sand", "template", "balls", "area IoU", "grain R", "clump R", "grain S",
                      "clump S"], rows, left=2)
            + "".join(_file_figures(d, out) for d in res.values()))


def _calibration_section(res, ref, out) -> str:
    if not res:
        return ""
    parts = []
    param = next((d.get("parameter") for d in res.values() if d.get("parameter")), "friction")
    for grading, tno, tno8 in (("uniform", "7.2", "8.2"), ("well", "7.3", "8.3")):
        curves = {s: g for s, d in res.items() for g in d.get("gradings", [])
                  if g.get("grading") == grading}
        if not curves:
            continue
        values = {round(p["value"], 4) for g in curves.values() for p in g.get("curve", [])}
        pfc_df = ref.get("repose_pfc2d_clumps")
        if pfc_df is not None and param == "friction":
            # the thesis's rows too, so its PFC2D values stand beside ours
            values |= {round(float(v), 4) for v in
                       pfc_df.loc[pfc_df["grading"] == grading, "friction"]}
        values = sorted(values)
        sands = list(curves)
        rows = []
        for v in values:
            row = [_num(v, 3)]
            for s in sands:
                pt = next((p for p in curves[s].get("curve", [])
                           if round(p["value"], 4) == v), None)
                pfc = _ref_value(ref, "repose_pfc2d_clumps", "repose_deg", grading=grading,
                                 friction=_fmt_fric(v), sand=s) if param == "friction" else None
                cell = "&ndash;" if pt is None else (
                    f"{pt['mean_deg']:.1f}" + (f" &plusmn; {pt['spread_deg']:.1f}"
                                               if pt.get("spread_deg") is not None else ""))
                if pfc is not None:
                    cell += f" <span class=\"note\">(PFC2D {pfc:.1f})</span>"
                row.append(cell)
            rows.append(row)
        rows.append(["lab value"] + [_num(curves[s].get("lab_deg"), 1) for s in sands])
        parts.append(f"<h3>{_e(_GRADING_NAME[grading])}: angle against {_e(param)} "
                     f"(thesis Table {tno})</h3>"
                     + _table([param] + [f"{s} (deg)" for s in sands], rows))
        fig, ax = plt.subplots(figsize=(6, 4))
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for i, s in enumerate(sands):
            c = colors[i % len(colors)]
            pts = sorted(curves[s].get("curve", []), key=lambda p: p["value"])
            if pts:
                ax.errorbar([p["value"] for p in pts], [p["mean_deg"] for p in pts],
                            yerr=[p.get("spread_deg") or 0 for p in pts], color=c, marker="o",
                            capsize=2, label=f"{s} (ours)")
            df = ref.get("repose_pfc2d_clumps")
            if df is not None and param == "friction":
                q = df[(df["grading"] == grading) & (df["sand"] == s)].sort_values("friction")
                if len(q):
                    ax.plot(q["friction"], q["repose_deg"], ls=":", color=c, marker="x")
            lab = curves[s].get("lab_deg")
            if lab is not None:
                ax.axhline(lab, color=c, lw=0.6, ls="--")
        ax.set_xlabel(param)
        ax.set_ylabel("angle of repose (deg)")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        parts.append(_fig_html(fig, f"{grading}: our DEM (solid), PFC2D thesis Table {tno} "
                                    "(dotted), lab angle (dashed)"))
        rows8 = []
        for s in sands:
            g = curves[s]
            pub = _ref_value(ref, "calibrated_friction_pfc2d", "friction", sand=s,
                             grading=grading) if param == "friction" else None
            rows8.append([_e(s), _num(g.get("value"), 3), _num(g.get("uncertainty"), 3),
                          _num(g.get("lab_deg"), 1), _num(pub, 3),
                          _e(g.get("note") or "")])
        parts.append(f"<h3>Calibrated {_e(param)}, {_e(grading)} (thesis Table {tno8})</h3>"
                     + _table(["sand", param, "±", "lab deg", "PFC2D (thesis)", "note"],
                              rows8))
    return ("<h2 id=\"calibration\">Virtual repose test and calibration "
            "(thesis Tables 7.2, 7.3, 8.2, 8.3)</h2>" + "".join(parts)
            + "".join(_file_figures(d, out) for d in res.values()))


def _fmt_fric(v: float) -> str:
    # The reference CSV prints frictions as 0.5, 0.6 ...
    return f"{v:g}"


def _validate_section(d, out) -> str:
    if not d:
        return ""
    rows = sorted(d.get("rows", []), key=lambda r: (not r.get("flag"), r.get("sand", "")))
    body = [[_e(r.get("sand")), _e(r.get("grading")), _num(r.get("measured_deg"), 1),
             _num(r.get("measured_sd_deg"), 1), _num(r.get("predicted_deg"), 1),
             _num(r.get("spread_deg"), 1), _num(r.get("residual_deg"), 1),
             "yes" if r.get("flag") else ""] for r in rows]
    figs = ""
    pts = [r for r in rows if r.get("measured_deg") is not None
           and r.get("predicted_deg") is not None]
    if pts:
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        for g, m in (("uniform", "o"), ("well", "s")):
            q = [r for r in pts if r.get("grading") == g]
            if q:
                ax.errorbar([r["measured_deg"] for r in q], [r["predicted_deg"] for r in q],
                            xerr=[r.get("measured_sd_deg") or 0 for r in q],
                            yerr=[r.get("spread_deg") or 0 for r in q], fmt=m, capsize=2,
                            label=g)
        lo = min(min(r["measured_deg"], r["predicted_deg"]) for r in pts) - 2
        hi = max(max(r["measured_deg"], r["predicted_deg"]) for r in pts) + 2
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel("measured angle (deg)")
        ax.set_ylabel("model angle (deg)")
        ax.legend(fontsize=8)
        ax.set_aspect("equal")
        figs = _fig_html(fig, "Parity: model against measurement")
        covs = [c for c in ("roundness", "sphericity", "cu", "d50_mm")
                if any(r.get(c) is not None for r in pts)]
        if covs:
            fig, axes = plt.subplots(1, len(covs), figsize=(3.2 * len(covs), 3), sharey=True,
                                     squeeze=False)
            for ax, c in zip(axes[0], covs, strict=True):
                for g, m in (("uniform", "o"), ("well", "s")):
                    q = [r for r in pts if r.get("grading") == g and r.get(c) is not None]
                    ax.scatter([r[c] for r in q],
                               [r["residual_deg"] if r.get("residual_deg") is not None
                                else r["measured_deg"] - r["predicted_deg"] for r in q],
                               marker=m, label=g)
                ax.axhline(0, color="k", lw=0.8)
                ax.set_xlabel(c)
                ax.grid(True, alpha=0.3)
            axes[0][0].set_ylabel("residual (deg)")
            axes[0][0].legend(fontsize=7)
            figs += _fig_html(fig, "Residual against the grains' measured properties")
    return ("<h2 id=\"validate\">Model against measurement</h2>"
            f"<p>RMSE {_num(d.get('rmse_deg'))} deg, MAE {_num(d.get('mae_deg'))} deg, "
            f"bias {_num(d.get('bias_deg'))} deg over {len(rows)} tests. "
            "Rows beyond the combined uncertainty first.</p>"
            + "".join(f'<p class="note">{_e(n)}</p>' for n in d.get("notes", []))
            + _table(["sand", "grading", "measured deg", "±", "model deg", "spread",
                      "residual", "beyond uncertainty"], body, left=2)
            + figs + _file_figures(d, out))


def _diagnose_section(d, out) -> str:
    if not d:
        return ""
    rows = [[_e(c.get("effect")), _num(c.get("strength"), 3),
             f"[{_num(c.get('low'), 3)}, {_num(c.get('high'), 3)}]",
             _num(c.get("explained_fraction"), 2), _num(c.get("cv_explained"), 2),
             _num(c.get("score"), 1),
             _num(c.get("identifiability"), 2), _e(", ".join(c.get("confusable_with") or []))]
            for c in d.get("candidates", [])]
    notes = "".join(f"<li>{_e(n)}</li>" for n in d.get("notes", []))
    return ("<h2 id=\"diagnose\">Diagnosis: which effect is missing</h2>"
            f"<p><b>{_e(d.get('verdict', ''))}</b></p>"
            + _table(["effect", "strength", "interval", "residual explained",
                      "held-out rows' error removed (cross-validated)", "score",
                      "identifiability", "confusable with"], rows)
            + (f"<ul>{notes}</ul>" if notes else "") + _file_figures(d, out))


def _values_text(step: dict) -> str:
    """A loop step's calibrated values, each with its 95 % interval or "not identifiable"
    (escaped for the page)."""
    from labkit.study.loop import interval_text

    bounds = step.get("parameter_bounds") or {}
    se = step.get("parameter_se") or {}
    return "; ".join(
        f"{_e(k)} = {_e(interval_text(v, se.get(k), *(bounds.get(k) or (None, None))))}"
        for k, v in (step.get("parameters") or {}).items())


def _loop_section(d, out) -> str:
    """The effect loop's history: each step's effects, error and verdict."""
    if not d:
        return ""

    rows = []
    for h in d.get("history", []):
        params = _values_text(h)
        rows.append([_e(h.get("label")), _num(h.get("rmse_deg")), _num(h.get("bias_deg")),
                     _num(h.get("chi2"), 1) + " / " + _num(h.get("dof"), 0),
                     _num(h.get("runs"), 0), params, _e(h.get("verdict") or ""),
                     _e(h.get("note") or "")])
    stop = d.get("stopped")
    comps = [(h.get("label"), h["compared"]) for h in d.get("history", [])
             if h.get("compared")]
    if d.get("stopped_comparison"):
        comps.append(("(not added)", d["stopped_comparison"]))
    return ("<h2 id=\"effect\">The effect loop: add what the diagnosis names, re-calibrate"
            "</h2>"
            + (f"<p>Stopped: {_e(stop)}.</p>" if stop else "")
            + _table(["step", "RMSE deg", "bias deg", "chi2 / dof", "new DEM runs",
                      "calibrated values (95 % interval)", "verdict", "note"], rows)
            + "".join(_comparison_html(label, c) for label, c in comps)
            + _file_figures(d, out))


def _comparison_html(label, c: dict) -> str:
    """A comparison of re-fits the loop ran before a step (the diagnosis's first candidate
    confusable with others, or its ranking no evidence): one row per alternative."""
    rows = [[_e(a["effect"]), _num(a["delta_bic"], 1),
             _num(a["chi2"], 1) + " / " + _num(a["dof"], 0), _num(a["rmse_deg"]),
             _e(a["strength"])] for a in c.get("alternatives", [])]
    return (f"<p>Before step {_e(label)}, each candidate re-fitted alone and compared: "
            f"{_e(c.get('message', ''))}.</p>"
            + _table(["effect", "delta-BIC", "chi2 / dof", "RMSE deg", "strength"], rows))


#: What the quick preset's angles are and are not (measured, benchmarks/README.md).
_QUICK_CAVEAT = (
    "Preset quick: heaps of 150-200 grains stopped before they are fully at rest; their "
    "angle scatters 3-6 deg from seed to seed and barely follows friction, so the model "
    "angles, calibrated values and errors below show that the chain runs, not numbers a "
    "lab could quote. Run the study with --preset standard for those (seed-mean standard "
    "error about 0.5 deg on uniform heaps; the README gives its time).")


def _unreached_text(curve, lab_deg) -> str:
    """Why friction alone was not calibrated (the lab angle is not between the model's
    angles at the two ends of the allowed range), from the sweep's points.

    Where the lab angle lies between two inner points, the model is not monotone in the
    parameter at this precision, which "cannot reach it" would hide.

    >>> _unreached_text([{"value": 0.3, "mean_deg": 34.9}, {"value": 0.65, "mean_deg": 26.3},
    ...                  {"value": 1.0, "mean_deg": 33.0}], 31.0)
    'not monotone: 34.9 deg at 0.3, 26.3 at 0.65, 33.0 at 1; the lab angle is not between the ends'
    >>> _unreached_text([{"value": 0.3, "mean_deg": 20.0}, {"value": 1.0, "mean_deg": 25.0}], 31.0)
    'cannot reach it: model 20.0-25.0 deg'
    """
    pts = sorted((p["value"], p["mean_deg"]) for p in curve
                 if p.get("mean_deg") == p.get("mean_deg"))
    if not pts:
        return "cannot reach it: no pour"
    angles = [a for _, a in pts]
    if lab_deg is not None and min(angles) <= float(lab_deg) <= max(angles):
        points = ", ".join(f"{a:.1f}{' deg' if k == 0 else ''} at {v:g}"
                           for k, (v, a) in enumerate(pts))
        return f"not monotone: {points}; the lab angle is not between the ends"
    return f"cannot reach it: model {min(angles):.1f}-{max(angles):.1f} deg"


def _summary_section(ok, preset: str) -> str:
    """What the study concluded, per sand and grading, before the detail sections."""
    from labkit.study.loop import interval_text

    cal = ok.get("calibrate", {})
    val = (ok.get("validate") or {}).get("study")
    loop = (ok.get("effect") or {}).get("study")
    diag = (ok.get("diagnose") or {}).get("study")
    if not cal and not val:
        return ""
    before = {(r["sand"], r["grading"]): r for r in (val or {}).get("rows", [])}
    after_rows = (loop or {}).get("rows_after") if loop and loop.get("added") else None
    after = {(r["sand"], r["grading"]): r for r in (after_rows or [])}
    added = (loop or {}).get("added") or []
    final = (loop or {}).get("final") or {}
    rows = []
    for sand, d in cal.items():
        for g in d.get("gradings", []):
            key = (sand, g.get("grading"))
            lo, hi = (g.get("bracket") or [None, None])
            if g.get("value") is not None and g["value"] == g["value"]:
                alone = interval_text(g["value"], g.get("uncertainty"), lo, hi)
            elif g.get("status") == "not_bracketed":
                alone = _unreached_text(g.get("curve", []), g.get("lab_deg"))
            else:
                alone = g.get("status") or "not calibrated"
            b, a = before.get(key, {}), after.get(key, {})
            last = a or b
            if not last:
                verdict = "not in the fit"
            elif last.get("flag"):
                verdict = f"disagrees (z = {last.get('z', float('nan')):+.1f})"
            else:
                verdict = "agrees within the uncertainty"
            rows.append([_e(sand), _e(g.get("grading")), _num(g.get("lab_deg"), 1),
                         _e(alone), _num(b.get("predicted_deg"), 1),
                         _num(b.get("residual_deg"), 1),
                         _e(", ".join(added) if added else "none"),
                         _num(a.get("predicted_deg"), 1) if a else "&ndash;",
                         _num(a.get("residual_deg"), 1) if a else "&ndash;", _e(verdict)])
    lines = []
    if val:
        lines.append(f"Friction alone (calibrated per sand over both gradings): RMSE "
                     f"{_num(val.get('rmse_deg'))} deg, bias {_num(val.get('bias_deg'))} deg.")
    if diag:
        lines.append(f"Diagnosis: {_e(diag.get('verdict', ''))}.")
    for h in (loop or {}).get("history", []):
        c = h.get("compared")
        if c:
            others = [t for t in c.get("tied", []) if t != c.get("best")]
            lines.append(f"Before step {_e(h.get('label'))}, the candidates were re-fitted "
                         f"alone and compared: {_e(c.get('best'))} fits best"
                         + (f", not told apart from {_e(', '.join(others))} by these tests"
                            if others else "") + " (the effect loop's section).")
    if loop and added:
        vals = _values_text(final)
        lines.append(f"Added {_e(', '.join(added))} and re-calibrated: RMSE "
                     f"{_num(final.get('rmse_deg'))} deg, bias {_num(final.get('bias_deg'))} "
                     f"deg. Calibrated values (95 % interval): {vals}.")
        lines.append(f"After it: {_e(final.get('verdict') or '')}.")
    if loop and loop.get("stopped"):
        lines.append(f"The loop stopped: {_e(loop['stopped'])}.")
    caveat = (f'<div class="fail-box">{_e(_QUICK_CAVEAT)}</div>' if preset == "quick"
              else "")
    return ('<h2 id="summary">What the study concluded</h2>' + caveat
            + "".join(f"<p>{x}</p>" for x in lines)
            + _table(["sand", "grading", "lab deg", "friction alone (95 %)",
                      "model, friction alone", "residual", "effect added",
                      "model after", "residual after", "verdict"], rows, left=2))


# ----------------------------------------------------------------------------- page
def build_report(run: dict, study, out, *, title: str | None = None) -> Path:
    """Write ``OUT/report.html`` from a chain run and return its path.

    Parameters
    ----------
    run : dict
        ``{"tasks": [TaskResult.to_dict(), ...], "preset": ..., "seconds": ...}`` (the
        content of ``study_run.json``).
    study : labkit.study.Study
    out : path-like
        The study's output folder (figures named by the steps are read from it).
    """
    out = Path(out)
    tasks = run.get("tasks", [])
    sands = [s.name for s in study.sands]
    steps = list(dict.fromkeys(t["step"] for t in tasks))
    ok = {}
    for t in tasks:
        if t["status"] in ("done", "cached") and t.get("data") is not None:
            ok.setdefault(t["step"], {})[t["target"]] = t["data"]
    ref = read_reference(study.reference)
    meas = None
    if study.measurements is not None and Path(study.measurements).is_file():
        try:
            meas = pd.read_csv(study.measurements)
        except (OSError, ValueError, pd.errors.ParserError):
            meas = None
    from labkit import __version__

    n_fail = sum(t["status"] == "failed" for t in tasks)
    n_skip = sum(t["status"] == "skipped" for t in tasks)
    when = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    secs = run.get("seconds")
    meta = (f"{len(sands)} sands; preset <b>{_e(run.get('preset', study.preset))}</b>; seed "
            f"{study.seed}; labkit {__version__}; written {when}"
            + (f"; chain time {secs:.0f} s" if secs is not None else "")
            + f"; {n_fail} failed, {n_skip} skipped tasks.")
    sections = [
        _summary_section(ok, run.get("preset", study.preset)),
        _status_section(tasks, sands, steps),
        _sieve_section(ok.get("sieve", {}), out),
        _gs_section(ok.get("gs", {}), ref, out),
        _shape_section(ok.get("shape", {}), ref, out),
        _repose_section(ok.get("repose", {}), ref, meas, out),
        _clumps_section(ok.get("clumps", {}), out),
        _calibration_section(ok.get("calibrate", {}), ref, out),
        _validate_section(ok.get("validate", {}).get("study"), out),
        _diagnose_section(ok.get("diagnose", {}).get("study"), out),
        _loop_section(ok.get("effect", {}).get("study"), out),
    ]
    plt.close("all")
    page = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title or study.name)}</title><style>{_CSS}</style></head><body>"
            f"<h1>{_e(title or study.name)}</h1><p class=\"meta\">{meta}</p>"
            + "".join(s for s in sections if s) + "</body></html>\n")
    return write_text(out / "report.html", page)
