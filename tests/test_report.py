"""``lmict report``: one self-contained page, checked in a real headless browser where Chromium is present."""

from __future__ import annotations

import os
import re
from html import unescape
from pathlib import Path

import pytest

from lmict.cli import main

ROOT = Path(__file__).resolve().parents[1]
#: screenshots of the rendered pages (build/ is git-ignored)
ARTIFACTS = Path(os.environ.get("LMICT_TEST_ARTIFACTS", ROOT / "build" / "test-artifacts"))
SECTIONS = ["conventions", "model", "split", "sector", "design", "certificate", "sampled", "simulation", "montecarlo",
            "lqr", "latency"]
FAST = ["--mc", "16", "--mc-t-final", "1", "--grid", "5", "--lqr-n", "8", "--calls", "2000"]


def _without_data_uris(html: str) -> str:
    return re.sub(r"data:[a-z+/]+;base64,[A-Za-z0-9+/=]+", "DATA", html)


def check_self_contained(html: str) -> None:
    """No scripts, no external resources: every image inline, no link to a network address."""
    bare = _without_data_uris(html)
    assert "<script" not in bare.lower() and "http://" not in bare and "https://" not in bare
    assert "<link" not in bare.lower() and "@import" not in bare and "url(" not in bare
    srcs = re.findall(r'src="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/") for s in srcs)


def check_in_browser(page: Path, name: str, n_figures: int) -> str:
    """Render ``page`` in headless Chromium: it loads, every figure decodes, the console stays clean, nothing
    is fetched but the page itself; saves a screenshot as a test artifact; returns the page's text."""
    import browser

    exe = browser.chromium()
    if exe is None:
        pytest.skip("chromium is not installed (apt-get install chromium; .ci/run does it as root): the page "
                    "was checked as HTML only")
    r = browser.open_page(page, exe)
    assert r.section_ids == SECTIONS
    assert len(r.images) == n_figures
    for img in r.images:
        assert img["complete"] and img["width"] > 100 and img["height"] > 100 and img["scheme"] == "data", img
        assert img["alt"]
    assert r.console_errors == [] and r.failed_loads == []
    assert r.requests[0] == page.resolve().as_uri()
    assert all(u.startswith("data:") for u in r.requests[1:]), [u[:60] for u in r.requests]
    assert r.screenshot.startswith(b"\x89PNG") and r.size[1] > 2000
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / f"report_{name}.png").write_bytes(r.screenshot)
    return r.text


def test_report_cartpole_is_one_self_contained_page_that_renders(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["-q", "report", "cartpole", "--out", str(out), *FAST, "--t-final", "9"]) == 0   # pulse at 8 s
    printed = capsys.readouterr().out
    page = out / "report.html"
    html = page.read_text(encoding="utf-8")
    plain = unescape(html)
    assert f"wrote {page}" in printed and "design CERTIFIED" in printed and (out / "design.json").is_file()
    check_self_contained(html)
    assert html.count("<img ") == 9
    for phrase in ("CERTIFIED.", "exact integer fraction-free elimination", "rigorous interval enclosures",
                   "LMIs stability (12)",
                   "V = ēᵀPē decays at least as e^(−2αt) with α = 1 1/s", "|τ| ≤ τ_max = 20 N", "|e_x| ≤ 0.4 m",
                   "M(q) =", "N(q, dq) =", "0 violations", "peak |τ| [N]", "Fig. 2: pole angle"):
        assert phrase in plain, phrase
    text = check_in_browser(page, "cartpole", 9)
    assert "NOT CERTIFIED" not in text and "C latency" in text


def test_an_uncertified_design_says_so_and_claims_nothing(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["-q", "report", "cartpole", "--mode", "paper", "--out", str(out), "--no-bench", "--mc", "40",
                 "--mc-t-final", "2", "--grid", "0", "--lqr-n", "0", "--t-final", "3"]) == 0
    assert "design NOT CERTIFIED" in capsys.readouterr().out
    html = (out / "report.html").read_text(encoding="utf-8")
    check_self_contained(html)
    assert "NOT CERTIFIED." in html and "nothing on this page is guaranteed" in html
    assert "From every start" not in html and "decays at least" not in html
    assert "FAILS" in html                                   # the failed checks are named
    assert "(certified)" not in html and "certified decay" not in html
    assert "n/a: left out (--no-bench)" in html
    assert 'id="sampled-na"' in html and "the continuous design is not certified" in html
    assert re.search(r"<strong>[1-9]\d* violations?\.</strong>", html)   # this sample finds counterexamples


def test_report_refuses_to_overwrite_before_any_work(tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.html").write_text("mine")
    assert main(["report", "cartpole", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "OutputPathError" in err and "report.html exists" in err and "Traceback" not in err
    assert (out / "report.html").read_text() == "mine" and not (out / "design.json").exists()


def test_a_malformed_start_is_refused_before_the_design(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", "cartpole", "--out", str(out), "--x0-plant=1,2,3"]) == 2
    err = capsys.readouterr().err
    assert "CommandLineError: --x0-plant has 3 entries; give 4 in the order ['theta', 'x', 'dtheta', 'dx']" in err
    assert not (out / "design.json").exists()


def test_report_without_a_compiler_says_na(tmp_path, monkeypatch, capsys):
    from lmict.codegen import build

    monkeypatch.setattr(build, "have_compiler", lambda cc=None: False)
    out = tmp_path / "rep"
    assert main(["-q", "report", "cartpole", "--out", str(out), "--mc", "0", "--grid", "0", "--lqr-n", "0",
                 "--scenario", "default", "--t-final", "1", "--sample-rate", "1000"]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "n/a: no C compiler on this machine" in html and "not run (-n 0)" in html
    # the sampled-data section: h* and gamma at the run's period, as the certificate of the saved design says
    from lmict.symbolic.files.designfile import load_controller
    from lmict.symbolic.library.plants import problem
    from lmict.symbolic.sampled.emulation import certify_sampled

    s = certify_sampled(load_controller(out / "design.json", problem("cartpole").plant), 1e-3)
    plain = unescape(html)
    assert f"<th>largest certified sample period h*</th><td>{s.h_star:.4e} s" in plain
    assert f"<th>at h = 1 ms</th><td>{'CERTIFIED' if s.certified else 'NOT certified'}: γ(h) ≤ {s.gamma:.6g}" in plain
