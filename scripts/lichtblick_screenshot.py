"""The screenshot in docs/log.md: a 15 s paper episode (with --video) in Lichtblick with the shipped layout.

    .venv/bin/python scripts/lichtblick_screenshot.py docs/lichtblick.png

Runs the episode into a temporary folder, serves it with the app (tests/browser.py), opens
it in headless Chromium seeked to t = 5 s, waits until the legends show the log's values
and the 3D and Image panels are drawn, closes the left sidebar and saves the page as a
PNG (about 250 KB; 256 colours if it would be over 280 KB).
"""

from __future__ import annotations

import argparse
import io
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

import browser  # noqa: E402  (tests/browser.py)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--seek", type=float, default=5.0, help="[s]")
    parser.add_argument("--timeout", type=float, default=90.0, help="[s]")
    args = parser.parse_args()
    reason = browser.missing()
    if reason:
        print(f"lichtblick_screenshot: {reason}", file=sys.stderr)
        return 2
    from PIL import Image
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp)
        cmd = [sys.executable, "-m", "hfpc", "run", "paper", "--duration", "15", "--video",
               "--no-plot", "--out", str(data), "--name", "paper"]  # fmt: skip
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        shutil.copy(browser.LAYOUT, data / "hfpc.json")
        layout = json.loads(browser.LAYOUT.read_text())
        n_rows = sum(len(c["paths"]) for pid, c in layout["configById"].items() if pid.startswith("Plot!"))
        with browser.static_server(browser.app_dir(), data) as server, sync_playwright() as p:
            exe = str(browser.chromium_path())
            chromium = p.chromium.launch(executable_path=exe, args=browser.CHROMIUM_ARGS)
            page = chromium.new_page(viewport=browser.VIEWPORT)
            page.goto(browser.file_url(server, "paper.mcap", "hfpc.json", args.seek))
            # every legend value shown, the Image panel has its canvas
            page.wait_for_function(
                """(n) => [...document.querySelectorAll('[data-testid="plot-legend-row-path-label"]')]
                      .filter(el => el.parentElement.nextElementSibling?.textContent.trim()).length === n""",
                arg=n_rows, timeout=args.timeout * 1000,
            )  # fmt: skip
            page.get_by_test_id("sidebar-close-left").click()  # more room for the panels
            deadline = time.monotonic() + args.timeout
            png = page.screenshot()
            while time.monotonic() < deadline:  # the panels have re-laid out and drawn: two equal shots
                again = page.screenshot()
                if again == png:
                    break
                png = again
            chromium.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    img = Image.open(io.BytesIO(png)).convert("RGB")
    img.save(args.out, optimize=True)
    if args.out.stat().st_size > 280_000:  # keep the docs' image small: 256 colours
        img.quantize(256, method=Image.Quantize.MEDIANCUT).save(args.out, optimize=True)
    print(f"{args.out}: {args.out.stat().st_size // 1024} KB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
