"""Open a hydronav report in headless Chromium and save a PNG screenshot of it.

    python scripts/screenshot_report.py OUT/report.html -o report.png [--width 1400 --height 4000]

Layout mistakes (tables overflowing, figures cut off) are easier to see in a
real browser than in the HTML. Uses Debian's ``chromium`` (``apt-get install
chromium``) with a fresh, empty profile, no network services and no sandbox
(containers), and exits with status 2 when no Chromium is installed.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
TIMEOUT_S = 120.0


def find_chromium() -> str | None:
    """The first Chromium-like browser on PATH, or ``None``."""
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(report: Path, png: Path, *, width: int = 1400, height: int = 4000) -> Path:
    """Render ``report`` at ``width`` x ``height`` px into ``png``; returns ``png``."""
    browser = find_chromium()
    if browser is None:
        raise FileNotFoundError("no chromium on PATH: apt-get install chromium")
    png = png.resolve()
    with tempfile.TemporaryDirectory(prefix="hydronav-chromium-") as profile:
        command = [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={width},{height}",
            report.resolve().as_uri(),
        ]
        result = subprocess.run(
            command, capture_output=True, text=True, timeout=TIMEOUT_S, check=False
        )
    if result.returncode != 0 or not png.is_file():
        raise RuntimeError(
            f"chromium failed (status {result.returncode}): {result.stderr.strip()[-500:]}"
        )
    return png


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="the report.html to render")
    parser.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--width", type=int, default=1400, help="window width, px")
    parser.add_argument("--height", type=int, default=4000, help="window height, px")
    args = parser.parse_args(argv)
    if not args.report.is_file():
        print(f"screenshot_report: no such report {args.report}", file=sys.stderr)
        return 1
    if find_chromium() is None:
        print(
            "screenshot_report: chromium is not installed (apt-get install chromium)",
            file=sys.stderr,
        )
        return 2
    out = screenshot(args.report, args.out, width=args.width, height=args.height)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
