"""Transfer: inter-task mappings, the case-based heuristic, the Algorithm-3 pipeline.

Bianchi et al. 2017, section 4, Algorithms 3 and 4.
"""

from tlharl.transfer.heuristic import CaseBasedHeuristic, Suggestions, suggestion_table
from tlharl.transfer.mapping import ActionMapping, FeatureLink, StateMapping, unit_scale
from tlharl.transfer.pipeline import SourceRun, TransferResult, learn_source, run_transfer

__all__ = [
    "ActionMapping",
    "CaseBasedHeuristic",
    "FeatureLink",
    "SourceRun",
    "StateMapping",
    "Suggestions",
    "TransferResult",
    "learn_source",
    "run_transfer",
    "suggestion_table",
    "unit_scale",
]
