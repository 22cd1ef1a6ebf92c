"""``satid compare``: several run folders side by side in one self-contained page."""

from __future__ import annotations

import base64
import re

from report_fixtures import build_run_folder

from runs.cli import main
from runs.report.page import read_run


def test_compare_overlays_two_runs_and_tabulates_both(tmp_path, capsys):
    build_run_folder(tmp_path / "one", max_iterations=1)
    build_run_folder(tmp_path / "two", max_iterations=2)
    out = tmp_path / "cmp"
    assert main(["compare", str(tmp_path / "one"), str(tmp_path / "two"), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"comparison written to {out / 'compare.html'}"
    html = (out / "compare.html").read_text(encoding="utf-8")
    for stem in ("compare_bode", "compare_uncertainty"):
        png = (out / "figures" / f"{stem}.png").read_bytes()
        assert f'src="data:image/png;base64,{base64.b64encode(png).decode()}"' in html
    outcome = html.split("<h2>Outcome</h2>", 1)[1].split("</table>", 1)[0]
    for name in ("one", "two"):
        status = read_run(tmp_path / name).summary["verdict"]["status"]
        assert f'<td class="text">{name}</td><td class="' in outcome
        assert re.search(f'<td class="text">{name}</td><td class="[a-z ]+">{status}[^<]*</td>'
                         f'<td>{1 if name == "one" else 2}</td>', outcome)
    modes = html.split("<h2>Identified modes</h2>", 1)[1].split("</table>", 1)[0]
    runs = [read_run(tmp_path / name) for name in ("one", "two")]
    expected = sum(len((run.summary or {}).get("modes") or run.model.modes()) for run in runs)
    assert expected >= 2
    lines = modes.split("<tr>")[1:]
    assert ">mode</th>" in lines[0] and ">one</th>" in lines[0] and ">two</th>" in lines[0]
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", line) for line in lines[1:]]
    assert all(len(row) == 3 for row in cells)  # wide: the mode, then one column per run
    assert sum(cell != "-" for row in cells for cell in row[1:]) == expected  # each mode once
    assert len(cells) < expected  # the two runs' common modes share rows


def test_compare_refuses_a_folder_that_is_no_run_before_writing(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["compare", str(tmp_path / "empty"), "--out", str(tmp_path / "cmp")]) == 2
    assert "is not a run folder (no study.toml)" in capsys.readouterr().err
    assert not (tmp_path / "cmp").exists()
