"""Outputs: what a user reads or runs.

* :mod:`~lqt_verify.outputs.report` — self-contained HTML + JSON reports and the index;
* :mod:`~lqt_verify.outputs.plots` — inline-SVG figures for the reports;
* :mod:`~lqt_verify.outputs.runner` — model specs, one evaluation per model, the process pool;
* :mod:`~lqt_verify.outputs.cli` — the ``lqt-verify`` command;
* :mod:`~lqt_verify.outputs.proofsteps` — the step printer of the standalone scripts in ``proofs/``.
"""
