"""OptFlow: landmark masks from the camera motion between consecutive places of one traversal (study, 3.1.2).

For images I0 (the target) and I1 (the next place of the same traversal):

1. dense Farneback optical flow I0 -> I1 on grayscale;
2. polar coordinates: direction and magnitude, each mapped to 0..255 and quantised to ``levels`` values;
3. a motion image in HSV (direction as hue, magnitude as value), its lower part cut away;
4. segmentation by colour: every distinct motion colour is a mask, split into connected components; large
   components are kept;
5. GrabCut on each (``refine.Refinement``).

Objects at different depths move differently in the image as the camera advances, so regions of one motion
colour tend to be one physical structure.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import cv2
import numpy as np

from landmarks.data.records import ImageRecord
from landmarks.masks.base import MaskJob, MaskResult, by_traversal, empty_masks, job_images, scale_length
from landmarks.masks.refine import Refinement


def farneback(
    gray0: np.ndarray,
    gray1: np.ndarray,
    pyr_scale: float = 0.5,
    levels: int = 6,
    winsize: int = 20,
    iterations: int = 5,
    poly_n: int = 7,
    poly_sigma: float = 1.7,
) -> np.ndarray:
    """Dense flow from ``gray0`` to ``gray1`` (uint8, H x W): (H, W, 2) float32 ``dx, dy`` at gray0's pixels."""
    return cv2.calcOpticalFlowFarneback(
        gray0, gray1, None, pyr_scale, levels, winsize, iterations, poly_n, poly_sigma, 0
    )


def quantise_levels(values: np.ndarray, levels: int) -> np.ndarray:
    """Quantise values in [0, 255] to ``levels`` equal bins 0 .. levels - 1 (int64)."""
    return np.minimum((values * levels / 256.0).astype(np.int64), levels - 1)


def motion_levels(
    flow: np.ndarray, levels: int = 10, direction_range: str = "full"
) -> tuple[np.ndarray, np.ndarray]:
    """Quantised direction and magnitude of a flow field.

    Magnitude is min-max normalised over the image to 0..255, then quantised to ``levels`` bins.

    Direction (``cv2.cartToPolar``'s angle, 0 .. 2 pi, image coordinates) is mapped to 0..255:

    - ``"full"`` (default): from its whole domain 0 .. 2 pi, in circular bins centred on 0, 2 pi / levels, ...
      so that purely horizontal motion sits in the middle of a bin and not on the wrap-around edge;
    - ``"image"``: min-max over the image, the literal reading of the study. A near-uniform direction (the
      camera turning) then has its noise stretched over all bins.

    Returns
    -------
    direction, magnitude : (H, W) int64 arrays in 0 .. levels - 1
    """
    magnitude, angle = cv2.cartToPolar(flow[..., 0], flow[..., 1])
    mag = cv2.normalize(magnitude, None, 0, 255, cv2.NORM_MINMAX)
    if direction_range == "full":
        # Half-bin rotation puts 0 rad at a bin centre; the modulo closes the circle.
        turns = (angle / (2 * np.pi) + 0.5 / levels) % 1.0
        direction = np.minimum((turns * levels).astype(np.int64), levels - 1)
    elif direction_range == "image":
        direction = quantise_levels(cv2.normalize(angle, None, 0, 255, cv2.NORM_MINMAX), levels)
    else:
        raise ValueError(f"direction_range must be 'full' or 'image', got {direction_range!r}")
    return direction, quantise_levels(mag, levels)


def motion_image(direction: np.ndarray, magnitude: np.ndarray, levels: int = 10) -> np.ndarray:
    """The HSV motion image (uint8, OpenCV ranges): hue from direction, full saturation, value from magnitude.

    Distinct (direction, magnitude) levels give distinct HSV colours.
    """
    hsv = np.empty(direction.shape + (3,), np.uint8)
    hsv[..., 0] = direction * 180 // levels
    hsv[..., 1] = 255
    hsv[..., 2] = magnitude * 255 // max(levels - 1, 1)
    return hsv


def segment_by_colour(image: np.ndarray) -> list[np.ndarray]:
    """One bool mask per distinct colour of an (H, W, 3) uint8 image, colours in ascending code order."""
    codes = image.astype(np.int64) @ np.array([1 << 16, 1 << 8, 1])
    return [codes == c for c in np.unique(codes)]


class OptFlowMasks:
    """OptFlow masks from a target image and the next place of its traversal.

    Parameters
    ----------
    pyr_scale, levels, iterations, poly_sigma : Farneback parameters (study: 0.5, 6, 5, 1.7).
    winsize : float
        Farneback averaging window at 640 wide (study: 20); scaled with the width, at least 3.
    poly_n : int
        Farneback polynomial-expansion neighbourhood. The study says 10; OpenCV documents 5 or 7 as the
        typical values, and 7 is the default here. OpenCV's CPU implementation also runs with 10, but its
        Gaussian weighting (poly_sigma 1.7) leaves almost no weight beyond 7 pixels from the centre: on a
        synthetic 3 px shift the flows for 7 and 10 differ by at most 0.003 px.
    quant_levels : int
        Quantisation levels of direction and magnitude (study: 10).
    direction_range : {"full", "image"}
        How the direction is mapped to 0..255 (see ``motion_levels``; "image" is the study's literal reading).
    keep_top : float
        Fraction of the image height, from the top, kept (study: 0.5).
    refine : Refinement
        Rough mask -> instance masks; conf: radius 0 (the study applies no morphology for this method), the
        rest as for Autodidact (``min_area`` 1500 px at 640 x 320).
    """

    def __init__(
        self,
        refine: Refinement,
        pyr_scale: float = 0.5,
        levels: int = 6,
        winsize: float = 20.0,
        iterations: int = 5,
        poly_n: int = 7,
        poly_sigma: float = 1.7,
        quant_levels: int = 10,
        direction_range: str = "full",
        keep_top: float = 0.5,
    ) -> None:
        if direction_range not in ("full", "image"):
            raise ValueError(f"OptFlowMasks: direction_range must be 'full' or 'image', got {direction_range!r}")
        self.pyr_scale = pyr_scale
        self.levels = levels
        self.winsize = winsize
        self.iterations = iterations
        self.poly_n = poly_n
        self.poly_sigma = poly_sigma
        self.quant_levels = quant_levels
        self.direction_range = direction_range
        self.keep_top = keep_top
        self.refine = refine

    def plan(self, records: Sequence[ImageRecord]) -> list[MaskJob]:
        """One job per image: ``targets = (image,)``, ``context = (next place of its traversal,)``; the last
        place of a traversal uses the previous one. Traversals of a single image give no jobs (their image gets
        no masks, see ``base.unplanned``)."""
        jobs = []
        for group in by_traversal(records).values():
            for i, r in enumerate(group):
                if len(group) > 1:
                    other = group[i + 1] if i + 1 < len(group) else group[i - 1]
                    jobs.append(MaskJob((r.image_id,), (other.image_id,)))
        return jobs

    def run(
        self, job: MaskJob, images: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord]
    ) -> MaskResult:
        """Masks of the target from its flow to the (first) context image."""
        imgs, h, w = job_images(job, images)
        top = max(1, int(round(h * self.keep_top)))
        allowed = np.zeros((h, w), bool)
        allowed[:top] = True
        hsv = self.motion(imgs[0], imgs[1])
        found = [empty_masks(h, w)]
        for segment in segment_by_colour(hsv[:top]):
            rough = np.zeros((h, w), bool)
            rough[:top] = segment
            found.append(self.refine(imgs[0], rough, allowed))
        return MaskResult({job.targets[0]: np.concatenate(found)})

    def motion(self, image0: np.ndarray, image1: np.ndarray) -> np.ndarray:
        """The quantised HSV motion image of ``image0`` (full height, uint8)."""
        w = image0.shape[1]
        flow = farneback(
            cv2.cvtColor(image0, cv2.COLOR_RGB2GRAY),
            cv2.cvtColor(image1, cv2.COLOR_RGB2GRAY),
            self.pyr_scale,
            self.levels,
            max(3, int(round(scale_length(self.winsize, w)))),
            self.iterations,
            self.poly_n,
            self.poly_sigma,
        )
        direction, magnitude = motion_levels(flow, self.quant_levels, self.direction_range)
        return motion_image(direction, magnitude, self.quant_levels)
