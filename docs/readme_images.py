"""Regenerate the README's two images from the code: `make readme-images`.

docs/default_end_effector_tracking.png: the tracking figure of a simulate run of the default
scenario; docs/default_animation_frame.png: one frame (t = 6 s) of its animation.
"""

import tempfile
from pathlib import Path

from PIL import Image

import aerialmanip_cg as am
from aerialmanip_cg.animation import Frames, animate
from aerialmanip_cg.figures import FIGURE_STEMS
from aerialmanip_cg.files import save_figure

DOCS = Path(__file__).resolve().parent


def main() -> None:
    result = am.simulate(am.load_scenario("default"))
    tracking = result.plot()[FIGURE_STEMS[1]]
    save_figure(tracking, DOCS / "default_end_effector_tracking.png", dpi=110)
    with tempfile.TemporaryDirectory() as tmp:
        short = am.simulate(am.load_scenario("default"), duration=6.0)
        gif = animate(Frames.of(short), Path(tmp) / "a.gif", fps=2)
        with Image.open(gif) as im:
            im.seek(im.n_frames - 1)
            im.convert("RGB").save(DOCS / "default_animation_frame.png")
    print(f"wrote {DOCS / 'default_end_effector_tracking.png'} and {DOCS / 'default_animation_frame.png'}")


if __name__ == "__main__":
    main()
