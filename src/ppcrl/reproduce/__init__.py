"""Reproduce the paper's §4 study in one call: ablation (Table 3), gain sensitivity
(Table 2), Figs 3–9 and a verdict on every claim, written as report.md/.html + results.json.

    >>> from ppcrl.reproduce import run_reproduce
    >>> results = run_reproduce(Path("runs/reproduce"), quick=True)   # doctest: +SKIP
"""

from ppcrl.reproduce.claims import evaluate_claims
from ppcrl.reproduce.run import run_reproduce
from ppcrl.reproduce.study import StudyPlan, run_study

__all__ = ["StudyPlan", "evaluate_claims", "run_reproduce", "run_study"]
