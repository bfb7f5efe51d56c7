"""Reports a navigation engineer looks at: figures, one self-contained HTML file, and the
``hydronav compare`` command that runs every estimator on the same data."""
