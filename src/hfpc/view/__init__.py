"""What a user looks at: the paper's figures, the live Foxglove view, camera video, MuJoCo's
viewer, and the Foxglove layout (:data:`LAYOUT`)."""

from importlib.resources import files
from pathlib import Path

LAYOUT = Path(str(files("hfpc.view").joinpath("layouts", "hfpc.json")))
"""The Foxglove layout shipped with the package."""
