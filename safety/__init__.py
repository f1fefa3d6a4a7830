"""The safety filter: VAD's three planning constraints as hard limits, by QP (OSQP) or NLP (CasADi + IPOPT).

numpy in, numpy out; never imports torch or `vad`.
"""
