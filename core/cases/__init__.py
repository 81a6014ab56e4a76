"""Workflows over one case: the :class:`~core.cases.case.Case` and :func:`run_case` (simulate and
identify), measured records (the measurements CSV, identification from records), and the paper's
presets as case files.

Imports every engine package below it (up to ``core.field``); the studies build on it.
"""
