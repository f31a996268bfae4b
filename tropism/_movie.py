"""The movie encoders of :mod:`tropism.render`: a GIF written frame by frame on one
palette (only the rectangle that changed), or an MP4 streamed to ffmpeg (imageio-ffmpeg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling import ScenarioError


def _gif_palette(images, colours: int = 255):
    """The movie's palette: ``colours`` colours of a few frames ``images`` (``(h, w, 3)``
    uint8), as a 1 x 1 image carrying it.

    Pillow's fast octree (``Image.quantize(method=FASTOCTREE)`` of the frames stacked,
    ``QuantOctree.c``) computed from the frames' colour histogram, which is all it reads:
    the same palette (checked against Pillow's in the tests), with a frame at a time in
    memory instead of the stack and Pillow's two copies of it (~25 MB at peak for four
    800 x 600 frames, a render's peak RSS). Colours fall into 16^3 fine and 4^3 coarse
    buckets; the palette is every coarse bucket still used once the most used fine
    buckets are taken out of it, then those fine buckets, each the mean of its colours.
    """
    from PIL import Image

    count = np.zeros(4096, np.int64)
    sums = np.zeros((4096, 3), np.int64)
    for a in images:
        c = np.asarray(a).reshape(-1, 3)
        fine = ((c[:, 0] >> 4).astype(np.intp) << 8) | ((c[:, 1] >> 4).astype(np.intp) << 4) \
            | (c[:, 2] >> 4)
        count += np.bincount(fine, minlength=4096)
        for j in range(3):  # float64 weights: integer sums exact far beyond a movie's
            sums[:, j] += np.bincount(fine, weights=c[:, j], minlength=4096).astype(np.int64)
    f = np.arange(4096)
    coarse_of = ((f >> 10) << 4) | (((f >> 6) & 3) << 2) | ((f >> 2) & 3)
    ccount = np.bincount(coarse_of, weights=count, minlength=64).astype(np.int64)
    csums = np.stack([np.bincount(coarse_of, weights=sums[:, j], minlength=64)
                      for j in range(3)], 1).astype(np.int64)
    n_coarse = min(int(np.count_nonzero(ccount)), colours)
    n_fine = colours - n_coarse
    order = np.argsort(-count, kind="stable")  # glibc's qsort is a (stable) merge sort
    fcount, fsums = count[order], sums[order]
    fmean = _bucket_means(fcount, fsums)
    home = ((fmean[:, 0] >> 6) << 4) | ((fmean[:, 1] >> 6) << 2) | (fmean[:, 2] >> 6)

    def take_out(lo: int, hi: int) -> None:  # fine buckets lo..hi-1 leave their coarse one
        np.subtract.at(ccount, home[lo:hi], fcount[lo:hi])
        np.subtract.at(csums, home[lo:hi], fsums[lo:hi])

    take_out(0, n_fine)
    while n_coarse > np.count_nonzero(ccount):  # coarse buckets emptied: more fine ones
        done, n_coarse = n_fine, int(np.count_nonzero(ccount))
        n_fine = colours - n_coarse
        take_out(done, n_fine)
    corder = np.argsort(-ccount, kind="stable")
    table = np.vstack([_bucket_means(ccount[corder], csums[corder])[:n_coarse],
                       fmean[:n_fine]])
    palette = Image.new("P", (1, 1))
    palette.putpalette(table.astype(np.uint8).reshape(-1).tolist())
    return palette


def _bucket_means(count: np.ndarray, sums: np.ndarray) -> np.ndarray:
    """Mean colour of each bucket as Pillow takes it: the sum over the count in single
    precision, truncated (0 for an empty bucket, which is never drawn)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        q = sums.astype(np.float32) / count.astype(np.float32)[:, None]
    return np.where(count[:, None] > 0, q, 0).astype(np.int64)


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
