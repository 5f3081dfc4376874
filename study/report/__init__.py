"""Reports from evaluated runs: the tables in the thesis's layout (``tables``), its findings (``findings``),
statistics (``stats``), the thesis's own numbers (``thesis``) and the figures (``plots``).

Reads what the scoring stages wrote (eval.json, curve.csv, runs.mcap); imports no simulator, torch or learning
code, except ``plots``, which draws the field.
"""
