"""The movie encoders of :mod:`tropism.render`: a GIF written frame by frame on one
palette (only the rectangle that changed), or an MP4 streamed to ffmpeg (imageio-ffmpeg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling import ScenarioError


def _gif_palette(images):
    """The movie's palette: 255 colours of a few frames ``images`` stacked (Pillow's fast
    octree), as a 1 x 1 image carrying it.

    The frames are pasted into the stack as they come and the quantized stack is dropped
    at once: the palette costs the stack and Pillow's two working copies of it, not
    also a list of the frames and their numpy stack (~12 MB of a render's peak at
    800 x 600).
    """
    from PIL import Image

    stack = None
    for k, a in enumerate(images):
        if stack is None:
            h, w = a.shape[:2]
            stack = Image.new("RGB", (w, 4 * h))
        stack.paste(Image.fromarray(a), (0, k * h))
        n = k + 1
    if n < 4:  # fewer frames than 4: the stack of those only
        stack = stack.crop((0, 0, w, n * h))
    colours = stack.quantize(255, method=Image.Quantize.FASTOCTREE).getpalette()
    del stack
    palette = Image.new("P", (1, 1))
    palette.putpalette(colours)
    return palette


def _write_gif(path: Path, images, fps: int, palette) -> None:
    """Write the frames to a looping GIF as they come.

    Every frame is mapped onto one ``palette`` (:func:`_gif_palette`: an adaptive
    palette per frame costs ~60 ms a frame, the mapping ~4 ms) and only the rectangle
    that changed since the previous frame is written (Pillow's
    ``GifImagePlugin.getheader`` / ``getdata``), so memory stays at two frames.
    """
    from PIL import GifImagePlugin, Image

    ms = int(round(1000 / fps))
    prev = None
    with open(path, "wb") as fh:
        for a in images:
            im = Image.fromarray(a).quantize(palette=palette, dither=Image.Dither.NONE)
            idx = np.asarray(im)
            if prev is None:
                head, _ = GifImagePlugin.getheader(im, None, {"loop": 0, "duration": ms,
                                                              "optimize": False})
                fh.write(b"".join(head))
                box = (0, 0, idx.shape[1], idx.shape[0])
            else:
                rows = np.flatnonzero((idx != prev).any(axis=1))
                cols = np.flatnonzero((idx != prev).any(axis=0))
                if rows.size == 0:  # unchanged: one pixel, so the frame still counts
                    rows = cols = np.array([0])
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
            part = im.crop(box) if box != (0, 0, idx.shape[1], idx.shape[0]) else im
            part.putpalette(palette.getpalette())
            fh.write(b"".join(GifImagePlugin.getdata(part, offset=box[:2], duration=ms)))
            prev = idx
        fh.write(b";")


def _write_mp4(path: Path, images, fps: int) -> None:
    try:
        import imageio.v2 as imageio

        writer = imageio.get_writer(str(path), fps=fps, codec="libx264", macro_block_size=8)
    except Exception as err:  # imageio-ffmpeg missing
        raise ScenarioError("movie", "MP4 needs imageio-ffmpeg; write a .gif instead") from err
    try:
        for a in images:
            writer.append_data(a)
    finally:
        writer.close()
