"""The reproduction's report: ``report.md`` and a self-contained
``report.html`` (figures embedded), from the summary and the files written."""

from __future__ import annotations

import base64
import datetime
import html
from pathlib import Path
from typing import Any

from grainlink.io import atomic_write_text
from grainlink.paper import PAPER


def _rows(summary: dict[str, Any]) -> list[list[str]]:
    out = []
    for name, c in summary["cases"].items():
        out.append([
            name,
            f"{c['stiffness_N_per_m'] / 1e6:.2f}",
            f"{c['static_stiffness_N_per_m'] / 1e6:.2f} – {c['static_stiffness_no_slip_N_per_m'] / 1e6:.2f}",
            f"{c['peak_force_N'] / 1e3:.2f}",
            f"{c['displacement_at_peak_m'] * 1e3:.4f}",
            f"{c['broken_bonds']} / {c['bonds']}",
            str(c["fragments"]),
            str(len(c["core_grains"])),
            "yes" if c["core_is_triangular"] else f"no ({c['core_hull_corners']} corners)",
        ])
    return out


HEADER = ["case", "stiffness (N/µm)", "static solves, frictionless – no-slip platens (N/µm)", "peak (kN)", "travel at peak (mm)",
          "broken bonds", "fragments", "core grains", "core triangular"]


def _ours(summary: dict[str, Any]) -> dict[str, Any]:
    cases = summary["cases"]
    intact = cases.get("intact")
    text = {}
    if intact:
        text["curve"] = (f"Linear up to a sharp peak of {intact['peak_force_N'] / 1e3:.2f} kN at "
                         f"{intact['displacement_at_peak_m'] * 1e3:.3f} mm, then a brittle drop; initial stiffness "
                         f"{intact['stiffness_N_per_m'] / 1e6:.1f} N/µm (static linear solves: "
                         f"{intact['static_stiffness_N_per_m'] / 1e6:.1f} N/µm with frictionless platens, "
                         f"{intact['static_stiffness_no_slip_N_per_m'] / 1e6:.1f} with no-slip ones). The experimental curves are not "
                         "in the text we have, so the comparison with the experiments' stiffness and threshold "
                         "cannot be made here.")
        text["core"] = (f"The intact sample ends in {intact['fragments']} fragments; the core (largest fragment "
                        f"touching a platen) has {len(intact['core_grains'])} grains "
                        f"({', '.join(map(str, intact['core_grains']))}); its hull has {intact['core_hull_corners']} "
                        f"corners: {'triangular' if intact['core_is_triangular'] else 'not triangular'}. It holds through "
                        f"{intact['core_bonds_intact']} intact bonds; {intact['core_bonds_broken']} bonds between its "
                        "grains broke (in the figure: the horizontal ones, in traction).")
    lines = []
    for name, c in cases.items():
        if name == "intact" or not intact:
            continue
        lines.append(f"{name}: stiffness {100 * (c['stiffness_N_per_m'] / intact['stiffness_N_per_m'] - 1):+.1f}%, "
                     f"peak {100 * (c['peak_force_N'] / intact['peak_force_N'] - 1):+.1f}% of the intact sample's; "
                     f"core {len(c['core_grains'])} grains{' (triangular)' if c['core_is_triangular'] else ''}")
    if lines:
        text["defects"] = "; ".join(lines) + "."
    return text


def write_report(out: Path, summary: dict[str, Any], case_files: dict[str, Any]) -> tuple[Path, Path]:
    out = Path(out)
    ours = _ours(summary)
    date = datetime.date.today().isoformat()
    st = summary.get("settings", {})
    md = [f"# Delenne, El Youssoufi & Bénet (2002): compression of the 33-cylinder samples", "",
          f"grainlink {summary['grainlink_version']}, {date}. Platen speed {st.get('speed_m_per_s')} m/s, "
          f"platen friction {st.get('platen_friction')}, grain friction {st.get('grain_friction')}, "
          f"contact law `{st.get('contact_law', {}).get('type')}`, local damping {st.get('local_damping')}, "
          f"dt {st.get('dt_s', 0):.3e} s. Test stops when the force falls below "
          f"{st.get('ruin_fraction')} of its peak after a rupture.", "",
          "## Results", "", "| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    md += ["| " + " | ".join(r) + " |" for r in _rows(summary)]
    md += ["", "![curves](curves.png)", "", "## The paper and us", ""]
    for key in ("curve", "core", "defects"):
        md += [f"- **Paper.** {PAPER[key]}", f"  **grainlink.** {ours.get(key, 'not run')}", ""]
    if summary.get("checks"):
        md += ["## Checks", ""]
        for name, c in summary["checks"].items():
            md.append(f"- {name}: {'passed' if c['passed'] else 'FAILED'} "
                      f"({', '.join(f'{k} = {v:.4g}' if isinstance(v, float) else f'{k} = {v}' for k, v in c.items() if k != 'passed')})")
        md.append("")
    md += ["## Cases", ""]
    for name, files in case_files.items():
        movie = Path(files["movie"]).name if "movie" in files else None
        md += [f"### {name}", "", f"![{name} curve]({name}/curve.png) ![{name} fracture]({name}/fracture.png)", ""]
        if movie:
            md += [f"Movie: [{name}/{movie}]({name}/{movie})", ""]
    md_path = atomic_write_text(out / "report.md", "\n".join(md) + "\n")

    def img(path: Path, alt: str) -> str:
        data = base64.b64encode(Path(path).read_bytes()).decode()
        return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}" style="max-width:49%">'

    h = ["<!doctype html><html><head><meta charset='utf-8'><title>grainlink: Delenne et al. 2002</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}table{border-collapse:collapse}"
         "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}</style></head><body>",
         f"<h1>Delenne, El Youssoufi &amp; Bénet (2002): compression of the 33-cylinder samples</h1><p>{html.escape(md[2])}</p>",
         "<h2>Results</h2><table><tr>" + "".join(f"<th>{html.escape(x)}</th>" for x in HEADER) + "</tr>"]
    for r in _rows(summary):
        h.append("<tr>" + "".join(f"<td>{html.escape(x)}</td>" for x in r) + "</tr>")
    h.append("</table>")
    h.append(img(out / "curves.png", "curves").replace("max-width:49%", "max-width:80%"))
    h.append("<h2>The paper and us</h2><table><tr><th>paper</th><th>grainlink</th></tr>")
    for key in ("curve", "core", "defects"):
        h.append(f"<tr><td style='text-align:left'>{html.escape(PAPER[key])}</td>"
                 f"<td style='text-align:left'>{html.escape(ours.get(key, 'not run'))}</td></tr>")
    h.append("</table>")
    if summary.get("checks"):
        h.append("<h2>Checks</h2><ul>")
        for name, c in summary["checks"].items():
            h.append(f"<li>{html.escape(name)}: <b>{'passed' if c['passed'] else 'FAILED'}</b> "
                     f"{html.escape(str({k: v for k, v in c.items() if k != 'passed'}))}</li>")
        h.append("</ul>")
    h.append("<h2>Cases</h2>")
    for name, files in case_files.items():
        h.append(f"<h3>{html.escape(name)}</h3>{img(files['curve_plot'], name + ' curve')}{img(files['fracture'], name + ' fracture')}")
        if "movie" in files:
            m = Path(files["movie"]).name
            h.append(f"<p>Movie: <a href='{name}/{m}'>{name}/{m}</a></p>")
    h.append("</body></html>")
    html_path = atomic_write_text(out / "report.html", "\n".join(h))
    return md_path, html_path
