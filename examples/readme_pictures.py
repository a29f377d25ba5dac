"""The README's pictures, made by the project's own commands: the UR5 cycle's figure, the thesis's Case I
comparison and a screenshot of the UR5 page in a headless browser (``piecewise_adaptive.viz.browser``).

Run ``python examples/readme_pictures.py [--out docs/pictures] [--duration S]`` (about a minute);
each PNG is written with an adaptive 256-colour palette to stay well under 150 kB.
"""

import argparse
import tempfile
from pathlib import Path

from PIL import Image

import piecewise_adaptive as pa
from piecewise_adaptive import viz
from piecewise_adaptive.plotting import plot_error_comparison, plot_result
from piecewise_adaptive.viz import browser as viz_browser


def small(png: Path) -> None:
    Image.open(png).convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT).save(png, optimize=True)
    print(f"wrote {png} ({png.stat().st_size / 1e3:.0f} kB)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/pictures"), help="folder for the PNGs")
    parser.add_argument("--duration", type=float, help="shorten every run to this many seconds [s]")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    def run(name: str) -> pa.Result:
        scenario = pa.load_scenario(name)
        return (scenario.replace(duration=args.duration) if args.duration else scenario).run()

    ur5 = run("ur5_payload_cycle")
    plot_result(ur5, args.out / "ur5_payload_cycle.png", "UR5 payload cycle: mode bank, empty ↔ 3 kg every 8 s")
    small(args.out / "ur5_payload_cycle.png")
    runs = {"mode bank": run("thesis_case1_adaptive"), "single estimate": run("thesis_case1_existing")}
    plot_error_comparison(runs, args.out / "thesis_case1_comparison.png",
                          "Thesis Case I: mode bank against single estimate", size=(10.0, 3.2))
    small(args.out / "thesis_case1_comparison.png")
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "ur5.html"
        viz.animate(ur5, page)
        shot = viz_browser.screenshot(page, args.out / "ur5_browser.png", seconds=min(12.0, ur5.t[-1]))
    small(shot)


if __name__ == "__main__":
    main()
