"""The safety filter: VAD's three planning constraints as hard limits, by QP (OSQP) or NLP (CasADi + IPOPT).

numpy in, numpy out; never imports torch or `vad`. `SafetyFilter(FilterConfig()).filter(FilterInput(...))`
returns a `FilterResult`; `safety.check` is the independent verifier; `safety.scene_io` reads and writes
the JSON-lines scene format (docs/scene_format.md).
"""

from safety.config import FilterConfig
from safety.filter import SafetyFilter
from safety.input import EgoState, FilterInput
from safety.result import FilterResult, FilterStatus, Margins

__all__ = ["SafetyFilter", "FilterConfig", "FilterInput", "FilterResult", "FilterStatus", "EgoState", "Margins"]
