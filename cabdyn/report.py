"""The cross-check report: one self-contained HTML file and a Markdown twin.

The content is built once as a list of blocks (headings, paragraphs, tables,
images) and rendered twice: to HTML with every image embedded as base64 (the
file can be mailed on its own) and to Markdown with relative image links.
With ``thesis=True`` the published BR-400 values are set beside the computed
ones (thesis Tables 3.3, 4.1 and 4.4), each computed lumped mode beside the
thesis mode whose Table 4.1 eigenvector it matches best.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cabdyn.thesis import (  # re-exported: the report is where these were first defined
    RECOVERED_INERTIA_KGM2,
    THESIS_CENTROID_M,
    THESIS_FE_HZ,
    THESIS_LUMPED_HZ,
    THESIS_MASS_KG,
    THESIS_MOTIONS,
    THESIS_SHAPES,
    is_thesis_model,
    match_to_thesis,
    thesis_match,
    thesis_reference,
)

if TYPE_CHECKING:
    from cabdyn.flexresponse import FlexResponse
    from cabdyn.inputs import RunInputs
    from cabdyn.pipeline import CrossCheck

__all__ = [
    "THESIS_CENTROID_M", "THESIS_FE_HZ", "THESIS_LUMPED_HZ", "THESIS_MASS_KG",
    "THESIS_MOTIONS", "THESIS_SHAPES", "Block", "build_blocks", "comparison_section",
    "fe_modes_section", "heading", "image", "limit_section", "lumped_section",
    "mass_section", "match_to_thesis", "paragraph", "table", "thesis_differences",
    "thesis_match", "thesis_reference", "to_html", "to_markdown", "write_reports",
]

@dataclass(frozen=True)
class Block:
    """One piece of the report: ``kind`` is heading, text, table or image."""

    kind: str
    text: str = ""
    headers: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()
    path: Path | None = None


def heading(text: str) -> Block:
    """A section heading."""
    return Block("heading", text)


def paragraph(text: str) -> Block:
    """A paragraph of plain text."""
    return Block("text", text)


def table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> Block:
    """A table with string cells."""
    return Block("table", headers=tuple(headers), rows=tuple(tuple(map(str, r)) for r in rows))


def image(path: Path, caption: str) -> Block:
    """An image (path relative to the report) with a caption."""
    return Block("image", caption, path=Path(path))


def _f(value: float, digits: int = 2) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def mass_section(result: CrossCheck, thesis: bool) -> list[Block]:
    """Mass, centroid and inertia (thesis Table 3.3), with the breakdown by set."""
    m = result.mass
    rows = [("this model (FE mass matrix)", _f(m.mass_kg), *(_f(c, 3) for c in m.centroid_m))]
    if thesis:
        rows += [(name, _f(THESIS_MASS_KG[name]), *(_f(c, 3) for c in THESIS_CENTROID_M[name]))
                 for name in THESIS_MASS_KG]
    J = m.inertia_kgm2
    blocks = [heading("Mass properties"),
              table(("source", "mass [kg]", "Xc [m]", "Yc [m]", "Zc [m]"), rows),
              paragraph("Inertia tensor about the centroid [kg m^2] (off-diagonal entries are "
                        "-int x y dm): " + "; ".join(
                            f"{a} {_f(J[i, j], 1)}" for a, (i, j) in
                            zip(("Jxx", "Jyy", "Jzz", "Jxy", "Jyz", "Jxz"),
                                ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))))
                        + ". Principal moments: "
                        + ", ".join(_f(v, 1) for v in m.principal_moments_kgm2) + ".")]
    if m.by_set:
        blocks.append(table(("contributor", "mass [kg]", "share [%]"),
                            [(k, _f(v.mass_kg), _f(100 * v.mass_kg / m.mass_kg, 1))
                             for k, v in m.by_set.items()]))
    return blocks


def lumped_section(result: CrossCheck, thesis: bool) -> list[Block]:
    """Lumped modes with their energy distribution (thesis Table 4.1)."""
    lm = result.lumped_modes
    names = result.lumped.axes.motion_names
    headers = ["mode", "f [Hz]", "dominant"] + [f"{n} [%]" for n in names]
    if thesis:
        headers += ["thesis Table 4.1 [Hz]", "thesis motion"]
        match = thesis_match(result)
    zeta = damping_ratios(result)
    headers.insert(3, "damping ratio [%]")
    rows = []
    for i, f in enumerate(lm.frequencies_hz):
        row = [str(i + 1), _f(f, 3), lm.dominant[i], _f(100 * zeta[i], 2),
               *(_f(e, 1) for e in lm.energy_pct[i])]
        if thesis:
            row += [_f(THESIS_LUMPED_HZ[match[i]]), THESIS_MOTIONS[match[i]]]
        rows.append(row)
    return [heading("Lumped model (FE mass properties on the FE mounts)"),
            paragraph("Undamped modes of the rigid body with the FE model's mass, centroid "
                      "and inertia on the same mounts; kinetic-energy share of each DOF. "
                      "Damping ratio: -Re(lambda) / |lambda| of the damped mode that "
                      "continues each undamped one (the mounts' viscous and hysteretic "
                      "damping)."),
            table(headers, rows)]


def damping_ratios(result: CrossCheck) -> np.ndarray:
    """Damping ratio of each undamped lumped mode (its damped continuation's).

    Returns
    -------
    (6,) float
        ``-Re(lambda) / |lambda|``, in the order of the undamped modes.
    """
    from cabdyn.lumped.modes import damped_modes

    damped = damped_modes(result.lumped)
    zeta = np.full(len(result.lumped_modes.frequencies_hz), np.nan)
    zeta[np.asarray(damped.undamped_index, dtype=int)] = damped.damping_ratios
    return zeta


def comparison_section(result: CrossCheck, thesis: bool) -> list[Block]:
    """Paired FE and lumped modes (thesis Table 4.4) and the MAC values."""
    c = result.comparison
    by_lumped = {p.lumped: p for p in c.pairs}
    headers = ["lumped mode", "dominant", "lumped [Hz]", "FE mode", "FE [Hz]", "error [%]",
               "MAC", "weighted MAC", "rigid fraction", "energy share", "cab strain [%]"]
    rows, thesis_rows = [], []
    match = thesis_match(result) if thesis else None
    for i, f in enumerate(c.lumped_frequencies_hz):
        p = by_lumped.get(i)
        row = [str(i + 1), result.lumped_modes.dominant[i], _f(f, 3)]
        if p is None:
            row += ["unpaired", "-", "-", "-", "-", "-", "-", "-"]
        else:
            row += [str(p.fe + 1), _f(c.fe_frequencies_hz[p.fe], 3),
                    _f(p.frequency_error_pct, 1), _f(p.mac, 3),
                    _f(c.weighted_mac[i, p.fe], 3), _f(c.rigid_fraction[p.fe], 3),
                    _f(c.energy_share[i, p.fe], 3), _f(100 * result.strain_share[p.fe], 1)]
        if match is not None:
            k = match[i]
            tl, tf = THESIS_LUMPED_HZ[k], THESIS_FE_HZ[k]
            thesis_rows.append((str(i + 1), result.lumped_modes.dominant[i], _f(f, 3),
                                row[4], THESIS_MOTIONS[k], _f(tl), _f(tf),
                                _f(100 * (tf - tl) / tl, 1)))
        rows.append(row)
    extra = [] if match is None else [
        paragraph("The thesis's values (Tables 4.1, 4.3 and 4.4) beside each lumped mode, "
                  "matched by mode shape:"),
        table(("lumped mode", "dominant", "lumped [Hz]", "FE [Hz]", "thesis motion",
               "thesis lumped [Hz]", "thesis FE [Hz]", "thesis error [%]"), thesis_rows)]
    return [heading("FE modes vs lumped modes"),
            paragraph(f"Each FE mode is projected M-orthogonally on the 6 rigid-body DOF at the "
                      f"FE centroid; the MAC compares these 6-vectors with the lumped modes, the "
                      f"weighted MAC compares them by kinetic energy (with the rigid-body mass "
                      f"matrix, so independently of units and cab size). Pairing is one-to-one, "
                      f"maximising the total weighted MAC over FE modes whose "
                      f"rigid fraction exceeds {c.threshold:g}; error = 100 (f_FE - f_lumped) "
                      f"/ f_lumped. Energy share: the part of the lumped mode's kinetic energy, "
                      f"as a rigid motion of the mesh, found in the FE mode (squared full-field "
                      f"cross-orthogonality); shares below 1 show how the cab's flexibility "
                      f"splits a mount mode among FE modes. Cab strain: the share of the FE mode's "
                      f"strain energy stored in the cab structure rather than the mounts; with "
                      f"a rigid fraction near 1 the frequency drop is about 1 - sqrt(1 - share) "
                      f"(compliance in series with the mounts). Stiffness scale of the cab: "
                      f"{result.stiffness_scale:g}."),
            table(headers, rows), *extra]


def _lowered(limit: CrossCheck) -> str:
    """Why the stiff-cab limit's factor is below the one asked for (empty if it is not)."""
    asked = limit.requested_scale
    if asked is None or asked == limit.stiffness_scale:
        return ""
    return (f" The factor is {limit.stiffness_scale:g} rather than {asked:g}: on a mesh this "
            f"fine, with the moduli x {asked:g} the mount modes would come within ten times "
            f"the zero-mode tolerance of the stiffened matrices' rounding level, where they "
            f"cannot be told from rigid-body modes (cabdyn.pipeline.stiff_limit_scale).")


def _made(limit: CrossCheck) -> str:
    """How the stiff-cab limit's modes were found (empty for its own eigen-solve)."""
    bounds = limit.fe_modes.bounds
    if bounds is None:
        return ""
    return (f" Its mount modes come from the modelled cab's modes and static flexibility "
            f"at the mounts (a reduced basis, no eigen-solve of the stiffened cab), each "
            f"frequency within {50 * float(bounds.max()):.2g} % of the stiffened cab's "
            f"(cabdyn.fem.stiffened).")


def limit_section(result: CrossCheck, limit: CrossCheck) -> list[Block]:
    """The stiff-cab limit beside the modelled cab: what the cab's flexibility does."""
    c, cl = result.comparison, limit.comparison
    flex = {p.lumped: p for p in c.pairs}
    rows = []
    for p in cl.pairs:
        f_limit = cl.fe_frequencies_hz[p.fe]
        q = flex.get(p.lumped)
        f_flex = c.fe_frequencies_hz[q.fe] if q is not None else float("nan")
        rows.append((str(p.lumped + 1), result.lumped_modes.dominant[p.lumped],
                     _f(cl.lumped_frequencies_hz[p.lumped], 3), _f(f_limit, 3),
                     _f(p.frequency_error_pct, 4), _f(p.mac, 4), _f(f_flex, 3),
                     _f(100 * (f_flex - f_limit) / f_limit, 1)))
    return [heading("Stiff-cab limit"),
            paragraph(f"The same FE model with every Young's and shear modulus multiplied by "
                      f"{limit.stiffness_scale:g}: its own modes move up by "
                      f"{np.sqrt(limit.stiffness_scale):.0f} times and the mount modes tend "
                      f"to those of the rigid cab, which checks the FE-to-lumped chain. The "
                      f"last column is the effect of the modelled cab's flexibility on each "
                      f"mount mode: 100 (f_FE - f_limit) / f_limit.{_made(limit)}"
                      f"{_lowered(limit)}"),
            table(("lumped mode", "dominant", "lumped [Hz]", "FE, stiff cab [Hz]",
                   "error [%]", "MAC", "FE, as modelled [Hz]", "flexibility [%]"), rows)]


def response_section(response: FlexResponse, charts: Mapping[str, Path]) -> list[Block]:
    """The base-excited response at every point, FE (flexible) against lumped (rigid)."""
    from cabdyn.core.mounts import DOFS
    from cabdyn.lumped.iso2631 import comfort_band

    fe, f = response.fe, response.frequencies
    how = (f"modal superposition of {fe.modes} FE modes (up to "
           f"{fe.mode_frequencies_hz[-1]:.1f} Hz)"
           + (" with the residual correction of the truncated ones" if fe.residual else "")
           + f", {fe.damping} damping from the mounts' dampers" if fe.method == "modal"
           else "a direct sparse solve at every frequency")
    first = response.first_departure_hz()
    blocks = [heading("Response at the points: flexible against rigid cab"),
              paragraph(f"The model's [excitation] ({len(response.inputs)} base inputs: "
                        f"{', '.join(response.inputs)}; {f.size} frequencies "
                        f"{f[0]:g}-{f[-1]:g} Hz) drives the FE cab on its mounts "
                        f"({how}) and its 6-DOF lumped model. The FE and lumped "
                        "transmissibilities part from "
                        + (f"{first:.3g} Hz" if first is not None else "nowhere in the band")
                        + " (first third-octave band with its RMS off by more than 20 % or "
                          "its FRAC below 0.9).")]
    names = response.lumped.axes.motion_names
    for pc in response.points:
        name = pc.attachment.point.name
        unit = ["m/s^2"] * 3 + ["rad/s^2"] * 3
        rows = [(d, names[k], unit[k], f"{pc.fe.rms[k]:.4g}", f"{pc.lumped.rms[k]:.4g}",
                 f"{100 * (pc.fe.rms[k] / pc.lumped.rms[k] - 1):+.1f}"
                 if pc.lumped.rms[k] > 0 else "-", response.weightings[k],
                 f"{pc.fe.weighted_rms[k]:.4g}", f"{pc.lumped.weighted_rms[k]:.4g}")
                for k, d in enumerate(DOFS)]
        blocks += [paragraph(f"{name}: ISO 2631-1 vibration total value a_v = "
                             f"{pc.fe.a_v:.4g} m/s^2 on the flexible cab "
                             f"({comfort_band(pc.fe.a_v)}) against {pc.lumped.a_v:.4g} m/s^2 "
                             f"on the rigid one ({comfort_band(pc.lumped.a_v)})."),
                   table(("dof", "motion", "unit", "FE RMS", "lumped RMS", "FE - lumped [%]",
                          "ISO weighting", "FE weighted RMS", "lumped weighted RMS"), rows)]
        if name in charts:
            blocks.append(image(charts[name], f"Acceleration PSDs at {name}: FE (solid) "
                                              "and lumped (dashed)"))
    blocks += [paragraph("Note: " + n) for n in response.notes]
    return blocks


def thesis_differences(result: CrossCheck) -> list[Block]:
    """What differs from the thesis, in numbers computed from ``result``."""
    m, c = result.mass, result.comparison
    k = thesis_match(result)
    thesis_fe = THESIS_MASS_KG["thesis FE (Table 3.3)"]
    centroid = np.asarray(THESIS_CENTROID_M["thesis FE (Table 3.3)"])
    lumped_dev = 100 * (c.lumped_frequencies_hz / np.asarray(THESIS_LUMPED_HZ)[k] - 1)
    ours = np.array([p.frequency_error_pct for p in c.pairs])
    tl, tf = np.asarray(THESIS_LUMPED_HZ), np.asarray(THESIS_FE_HZ)
    theirs = 100 * (tf / tl - 1)
    J = np.diag(m.inertia_kgm2)
    J_dev = np.round(100 * (J / np.asarray(RECOVERED_INERTIA_KGM2) - 1), 1) + 0.0  # no -0.0
    worst = int(np.argmax(np.abs(lumped_dev)))
    text = [
        f"Mass {_f(round(100 * (m.mass_kg / thesis_fe - 1), 2) + 0.0, 2)} % and centroid "
        f"{_f(1000 * float(np.linalg.norm(m.centroid_m - centroid)), 1)} mm from the "
        f"thesis's FE values (Table 3.3), which the model was built to match.",
        f"The thesis prints no inertia tensor; this model's (Jxx, Jyy, Jzz = "
        f"{', '.join(_f(v, 1) for v in J)} kg m^2) differs by "
        f"{', '.join(_f(v, 1) for v in J_dev)} % from the values that reproduce Table 4.1 "
        f"(recovered by fitting the thesis's lumped model: "
        f"{', '.join(_f(v, 1) for v in RECOVERED_INERTIA_KGM2)} kg m^2; they give 2.537 Hz "
        f"for the 2.50 Hz lateral mode), and the lumped frequencies differ from Table 4.1 "
        f"by {_f(lumped_dev.min(), 1)} to {_f(lumped_dev.max(), 1)} % (rows matched by "
        f"mode shape), most in {result.lumped_modes.dominant[worst]} "
        f"({_f(lumped_dev[worst], 1)} %).",
    ]
    if ours.size:
        text.append(
            f"Cab flexibility changes the paired mount frequencies by {_f(ours.min(), 1)} to "
            f"{_f(ours.max(), 1)} % here and by {_f(theirs.min(), 1)} to "
            f"{_f(theirs.max(), 1)} % in the thesis. How much each mode drops depends on "
            f"the stiffness near the mounts (brackets, joints, floor), which the thesis "
            f"does not print; its FE model was also condensed to 10 master DOF. The "
            f"discussion is in docs/br400-results.md.")
    return [heading("Differences from the thesis"), paragraph(" ".join(text))]


def fe_modes_section(result: CrossCheck) -> list[Block]:
    """Every computed FE mode: frequency, rigid fraction, label, role."""
    c = result.comparison
    partner = {p.fe: p.lumped for p in c.pairs}
    unpaired = set(c.unpaired_rigid.tolist())
    rows = []
    for j, f in enumerate(c.fe_frequencies_hz):
        role = (f"paired with lumped {partner[j] + 1}" if j in partner
                else "rigid, unpaired" if j in unpaired else "structural")
        rows.append((str(j + 1), _f(f, 3), _f(c.rigid_fraction[j], 3),
                     _f(100 * result.strain_share[j], 1), result.fe_labels[j], role))
    structural = [str(j + 1) for j in c.structural]
    return [heading("FE modes"),
            paragraph("Structural modes (rigid fraction at or below the threshold: panel and "
                      "frame deformation): " + (", ".join(structural) or "none") + "."),
            table(("FE mode", "f [Hz]", "rigid fraction", "cab strain [%]", "dominant", "role"),
                  rows)]


def build_blocks(result: CrossCheck, charts: dict[str, Path], images: Sequence[Path],
                 thesis: bool, limit: CrossCheck | None = None,
                 captions: Mapping[Path, str] | None = None,
                 inputs: RunInputs | None = None, response: FlexResponse | None = None,
                 response_charts: Mapping[str, Path] | None = None) -> list[Block]:
    """The report's content.

    Parameters
    ----------
    result : CrossCheck
    charts : dict of str to Path
        Chart files by key (``"mac"``, ``"frequencies"``, ...), relative to the report.
    images : sequence of Path
        Mode images relative to the report; the ``*_sheet.png`` ones are shown.
    thesis : bool
        Set the thesis's values beside the computed ones.
    limit : CrossCheck, optional
        The stiff-cab limit.
    captions : mapping of Path to str, optional
        Caption of an image (default: its file name).
    inputs : RunInputs, optional
        Listed in an "Inputs" section.
    response : FlexResponse, optional
        FE against lumped response at the points (:func:`response_section`).
    response_charts : mapping of str to Path, optional
        Its PSD figure per point name, relative to the report.

    Returns
    -------
    list of Block
    """
    captions = captions or {}
    name = Path(str(result.model.source or result.model.mesh.source)).name
    blocks = [heading(f"Cab cross-check: {name}"),
              paragraph(f"{result.model.n_nodes} nodes, {result.system.ndof} DOF; "
                        f"{len(result.comparison.fe_frequencies_hz)} FE modes computed, "
                        f"{len(result.comparison.pairs)} paired with the 6 lumped modes.")]
    blocks += mass_section(result, thesis)
    blocks += lumped_section(result, thesis)
    blocks += comparison_section(result, thesis)
    if limit is not None:
        blocks += limit_section(result, limit)
    if thesis and is_thesis_model(result.model.source or ""):
        blocks += thesis_differences(result)
    elif thesis:
        blocks.append(paragraph("The thesis columns are the published values of the BR-400 "
                                "cab (1985), shown for reference only: this model is not the "
                                "BR-400 model, and no statement here compares it with that "
                                "study."))
    for key, caption in (("frequencies", "Paired frequencies"), ("mac", "MAC (lumped x FE)"),
                         ("weighted_mac", "Mass-weighted MAC"),
                         ("energy_share", "Energy share of the lumped modes in the FE modes")):
        if key in charts:
            blocks.append(image(charts[key], caption))
    if response is not None:
        blocks += response_section(response, response_charts or {})
    blocks += fe_modes_section(result)
    sheets = [p for p in images if p.name.endswith("_sheet.png")]
    if sheets:
        blocks.append(heading("Mode shapes"))
        blocks += [image(p, captions.get(p, p.stem.replace("_sheet", "").replace("_", " ")))
                   for p in sheets]
    blocks += [image(p, "The lumped modes drawn as rigid motions of the cab (isometric)")
               for p in images if p.name == "lumped_modes_iso.png"]
    blocks.append(paragraph("ParaView: paraview/modes.xdmf with its arrays in modes.h5 (one "
                            "time step per mode, time = frequency in Hz; apply Warp By Vector "
                            "on 'displacement'; cell data 'part' (paraview/parts.csv), "
                            "'thickness_m', 'section_area_m2'), paraview/modes.vtu (every mode "
                            "as point data) and paraview/cab.vtm (mesh, mounts and point "
                            "masses as named blocks)."))
    if inputs is not None:
        from cabdyn.inputs import inputs_section

        blocks += inputs_section(inputs)
    return blocks


def to_markdown(blocks: Sequence[Block]) -> str:
    """Markdown text of the blocks (images as relative links)."""
    out = []
    first = True
    for b in blocks:
        if b.kind == "heading":
            out.append(("# " if first else "## ") + b.text)
            first = False
        elif b.kind == "text":
            out.append(b.text)
        elif b.kind == "table":
            out.append("| " + " | ".join(b.headers) + " |")
            out.append("|" + "---|" * len(b.headers))
            out.extend("| " + " | ".join(r) + " |" for r in b.rows)
        elif b.kind == "image":
            out.append(f"![{b.text}]({b.path.as_posix()})")
        out.append("")
    return "\n".join(out)


_CSS = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;margin:0.5em 0;max-width:100%}"
        "td,th{border:1px solid #bbb;padding:2px 4px;font-size:0.8em;text-align:right}"
        "td{white-space:nowrap}"
        "th{background:#eee;font-weight:normal}img{max-width:100%;height:auto}"
        "figure{margin:1em 0}p{overflow-wrap:anywhere}")


def to_html(blocks: Sequence[Block], root: Path) -> str:
    """A self-contained HTML page; images read from ``root`` and embedded as base64."""
    e = html.escape
    body = []
    first = True
    for b in blocks:
        if b.kind == "heading":
            tag = "h1" if first else "h2"
            first = False
            body.append(f"<{tag}>{e(b.text)}</{tag}>")
        elif b.kind == "text":
            body.append(f"<p>{e(b.text)}</p>")
        elif b.kind == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in b.headers)
            rows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>"
                           for r in b.rows)
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
        elif b.kind == "image":
            data = base64.b64encode((root / b.path).read_bytes()).decode("ascii")
            body.append(f'<figure><img alt="{e(b.text)}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{e(b.text)}</figcaption></figure>")
    title = e(blocks[0].text) if blocks else "cabdyn report"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{title}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def write_reports(result: CrossCheck, root: Path, *, charts: dict[str, Path],
                  images: Sequence[Path], thesis: bool = False,
                  limit: CrossCheck | None = None,
                  captions: Mapping[Path, str] | None = None,
                  inputs: RunInputs | None = None, pdf: bool = False,
                  response: FlexResponse | None = None,
                  response_charts: Mapping[str, Path] | None = None) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.md`` into ``root`` (images already there).

    Parameters are those of :func:`build_blocks`, and

    pdf : bool
        Also write ``report.pdf``, the same content on A4 pages
        (:func:`cabdyn.reportpdf.write_pdf`).

    Returns
    -------
    (Path, Path)
        The HTML and Markdown files.
    """
    blocks = build_blocks(result, charts, images, thesis, limit, captions, inputs,
                          response, response_charts)
    md = root / "report.md"
    md.write_text(to_markdown(blocks))
    page = root / "report.html"
    page.write_text(to_html(blocks, root))
    if pdf:
        from cabdyn.reportpdf import write_pdf

        write_pdf(blocks, root, root / "report.pdf")
    return page, md
