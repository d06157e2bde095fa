"""The alvap CLI: help, user mistakes (one line, exit 2, nothing written)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.cli import main

COMMANDS = ["reproduce", "run", "gs-design", "vehicle"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize("cmd", [[]] + [[c] for c in COMMANDS])
def test_help_works_everywhere(cmd):
    p = _run(*cmd, "--help")
    assert p.returncode == 0 and "usage: alvap" in p.stdout


def _one_line_error(p: subprocess.CompletedProcess, pattern: str) -> None:
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert pattern in lines[0], lines[0]


def test_unknown_command_and_bad_choice():
    _one_line_error(_run("fly"), "invalid choice")
    _one_line_error(_run("reproduce", "--controllers", "pid"), "invalid choice")


def test_unknown_case_is_refused_and_nothing_written(tmp_path):
    out = tmp_path / "out"
    _one_line_error(_run("reproduce", "--out", str(out), "--cases", "tornado"), "unknown case")
    assert not out.exists()


def test_malformed_vehicle_is_refused_and_nothing_written(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,V_mps\n0,1\n")
    out = tmp_path / "out"
    _one_line_error(_run("reproduce", "--out", str(out), "--vehicle", str(bad)), "missing column")
    assert not out.exists()


def test_bad_run_config_names_file_and_key(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[run]\ncontroller = "smc"\n[wind]\ntype = "gust"\namplitude_mps = "big"\n'
                   'onset_s = 1.0\nduration_s = 1.0\n')
    out = tmp_path / "out"
    _one_line_error(_run("run", str(cfg), "--out", str(out)), "wind.amplitude_mps: 'big' is not")
    assert not out.exists()
    cfg.write_text('[run]\ncontroller = "smc"\nspeed = 3\n')
    _one_line_error(_run("run", str(cfg), "--out", str(out)), "unknown key(s) speed")
    cfg.write_text('[run\ncontroller = "smc"\n')
    _one_line_error(_run("run", str(cfg), "--out", str(out)), "not valid TOML")
    _one_line_error(_run("run", str(tmp_path / "none.toml")), "file not found")


def test_out_must_be_a_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    _one_line_error(_run("reproduce", "--out", str(f), "--cases", "nominal"), "not a directory")


def test_run_writes_log_figure_and_prints_metrics(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text('[run]\nname = "short"\ncontroller = "gs"\nduration_s = 20.0\n'
                   '[wind]\ntype = "gust"\namplitude_mps = 9.0\nonset_s = 5.0\nduration_s = 2.0\n')
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "rate_err_rms" in out
    log = tmp_path / "o" / "short_gs.csv"
    lines = log.read_text().splitlines()
    assert len(lines) == 1 + 2000 and lines[0].startswith("t_s [s],q_c [rad/s]")
    assert (tmp_path / "o" / "short_gs.png").stat().st_size > 10000
    assert not list((tmp_path / "o").glob(".*"))  # no temp files left


def test_reproduce_subset_writes_tables_logs_and_figures(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--out", str(out), "--cases", "nominal", "gust", "-q"]) == 0
    printed = capsys.readouterr().out
    assert "| nominal | smc |" in printed and "SMC better on all four" in printed
    for f in ("metrics.csv", "metrics.md", "summary.md", "gs_frozen_check.md",
              "logs/nominal_smc.csv", "logs/gust_gs.csv", "figures/fig3_nominal.png",
              "figures/fig4a_gust.png", "figures/fig4b_wind_gust.png",
              "figures/fig8_kc_schedule.png", "figures/fig2_pitch_program.png"):
        assert (out / f).stat().st_size > 0, f
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 4


def test_vehicle_command_summarises(capsys):
    from pysim.vehicle import default_vehicle_path

    assert main(["vehicle", str(default_vehicle_path())]) == 0
    assert "14 rows" in capsys.readouterr().out
