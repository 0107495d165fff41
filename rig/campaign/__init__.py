"""Campaigns: many runs of the experiment on Dask (`rig sweep`) and gain tuning with Optuna (`rig tune`).

spec (what runs), store (SQLite, one row per run), executor (Dask), sweep (the whole campaign), summary and
plots (what the runs say), tune (Optuna over the same cluster). Nothing here is imported by `rig run`.
"""
