"""Whole bag archives: discovery, a resumable manifest, local or Dask execution, a summary.

``hydronav batch`` (see docs/batch.md) finds every mission under the given
folders, runs one reconstruction per mission on a process pool or a Dask
cluster, records each outcome in ``OUT/manifest.json`` as it finishes, and
writes ``OUT/summary.csv`` and ``OUT/index.html``.
"""
