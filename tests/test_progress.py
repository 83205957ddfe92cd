"""Progress on stderr for long silent work, and silence for short work: a large compile is
announced and timed, a long simulation draws a bar, the planner counts IPOPT's iterations."""
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import codegen, continuous


@pytest.fixture
def fake_cc(tmp_path):
    """A 'compiler' that writes an empty library where ``-o`` says (no C is compiled)."""
    cc = tmp_path / "fake-cc"
    cc.write_text('#!/bin/sh\nif [ "$1" = "--version" ]; then echo "fake-cc 1.0"; exit 0; fi\n'
                  'while [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then shift; : > "$1"; fi; shift; done\n')
    cc.chmod(0o755)
    return str(cc)


def test_a_build_above_the_size_threshold_is_announced_and_timed(tmp_path, fake_cc, capsys, monkeypatch):
    source = tmp_path / "generated"
    source.mkdir()
    (source / "toy.c").write_text("/* generated */\n" + "int x;\n" * 200)  # 1,416 bytes
    generated = codegen.GeneratedCode(name="toy", directory=source, files=("toy.c",), functions={}, interface={})
    codegen.build(generated, tmp_path / "small", fake_cc)
    assert capsys.readouterr().err == ""  # below ANNOUNCE_C_BYTES (250 kB): silent
    monkeypatch.setattr(codegen, "ANNOUNCE_C_BYTES", 1000)
    codegen.build(generated, tmp_path / "large", fake_cc)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"mm_casadi: compiling toy (0.00 MB of C, {fake_cc} -O3") and err[0].endswith("...")
    assert err[1].startswith("mm_casadi: compiled toy in ") and err[1].endswith(" s")


@pytest.mark.parametrize("threshold, shown", [(None, False), (10, True)])
def test_a_simulation_of_many_steps_draws_a_bar_and_a_short_one_does_not(paper, capsys, monkeypatch,
                                                                         threshold, shown):
    if threshold is not None:
        monkeypatch.setattr(continuous, "PROGRESS_STEPS", threshold)
    result = mm.simulate(paper.robot, paper.controller, paper.trajectory, 0.02,
                         paper.q0, paper.z0, method="rk4", dt=1e-3, preflight=False)
    assert result.completed and result.t.size == 21
    err = capsys.readouterr().err
    assert ("simulate (rk4, dt = 0.001 s)" in err) == shown and ("step" in err) == shown
    assert np.isfinite(result.q).all()
