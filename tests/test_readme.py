"""The README's examples run: its Python snippet executes and its TOML model file loads and checks."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_python_snippet_runs(capsys):
    (code,) = _blocks("python")
    exec(compile(code, str(README), "exec"), {})  # noqa: S102 - our own README
    text = capsys.readouterr().out
    out = text.split()
    dare_residual, rho = float(out[0]), float(out[1])
    assert dare_residual < 1e-9 and 0 < rho < 1
    # lqt_verify.check with the model-file defaults: the README's problem satisfies Theorems 1 and 2
    assert "{'thm1_stability': 'confirmed', 'thm2_zero_error': 'confirmed'}" in text


def test_toml_model_loads_and_its_theorems_hold(tmp_path):
    from lqt_verify.checks import run_checks
    from lqt_verify.models.modelfile import load_model

    (text,) = _blocks("toml")
    path = tmp_path / "readme_model.toml"
    path.write_text(text, encoding="utf-8")
    v = load_model(path)
    verdicts = {r.id: r.verdict for r in run_checks(v, only=["thm1_stability", "thm2_zero_error"])}
    assert verdicts == {"thm1_stability": "confirmed", "thm2_zero_error": "confirmed"}
