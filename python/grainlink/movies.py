"""Movies of a test: the sample's ruin beside its force curve. They read
recorded snapshots, never a live simulation."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from grainlink import plots
from grainlink.analysis import fragments
from grainlink.io import atomic_target

if TYPE_CHECKING:
    from grainlink.simulation import BondBroken

plt = plots.plt


def _frames(snapshots: Sequence[dict[str, Any]], radii: np.ndarray, bond_rows: np.ndarray, bond_ids: np.ndarray, events: Sequence[BondBroken],
            curve: tuple[Any, Any], title: str, max_frames: int, magnify: float, platens: bool = True) -> Iterator[np.ndarray]:
    """Yields RGB frames (H, W, 3) uint8. Grain displacements (not sizes) are
    drawn ``magnify`` times larger: sub-millimetre motions become visible."""
    disp, force = np.asarray(curve[0]), np.asarray(curve[1])
    idx = np.unique(np.linspace(0, len(snapshots) - 1, min(max_frames, len(snapshots))).round().astype(int))
    fig = plt.figure(figsize=(11, 4.8), dpi=100)
    ax_s = fig.add_axes((0.01, 0.05, 0.46, 0.85))
    ax_c = fig.add_axes((0.56, 0.13, 0.41, 0.75))
    ax_c.plot(disp * 1e3, force * 1e-3, color="0.75", lw=1)
    (trace,) = ax_c.plot([], [], color="tab:blue", lw=1.8)
    (dot,) = ax_c.plot([], [], "o", color="tab:red")
    ax_c.set_xlabel("upper platen travel (mm)")
    ax_c.set_ylabel("force (kN)")
    ax_c.set_xlim(0, disp.max() * 1e3 * 1.02)
    ax_c.set_ylim(0, force.max() * 1e-3 * 1.1)
    ax_c.grid(alpha=0.3)
    index_of = {int(b): k for k, b in enumerate(bond_ids)}
    ref = snapshots[0]["positions"]
    low = ref[:, 1].min() - radii.max()
    for k in idx:
        snap = snapshots[k]
        ax_s.cla()
        intact = snap["bond_intact"]
        labels = fragments(len(radii), bond_rows, intact)
        shown = ref + magnify * (snap["positions"] - ref)
        broken: list[plots.BrokenMark] = []
        for e in events:
            if e.time <= snap["time"]:
                i, j = bond_rows[index_of[e.bond_id]]
                x, y = 0.5 * (shown[i] + shown[j])
                broken.append((float(x), float(y), plots.dominant_term(e.terms)))
        top = ref[:, 1].max() + radii.max() - magnify * snap["displacement"]
        plots.draw_sample(ax_s, shown, radii, bond_rows, intact, labels, broken, (low, top) if platens else None)
        ax_s.set_title(f"{title}   t = {snap['time'] * 1e3:7.3f} ms   broken bonds: {int((~intact).sum())}\n"
                       f"displacements drawn ×{magnify:g}", fontsize=10)
        sel = disp <= snap["displacement"] + 1e-15
        trace.set_data(disp[sel] * 1e3, force[sel] * 1e-3)
        dot.set_data([snap["displacement"] * 1e3], [snap["force"] * 1e-3])
        fig.canvas.draw()
        canvas = fig.canvas
        assert isinstance(canvas, FigureCanvasAgg)  # plots.py selects the Agg backend
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)


def write_movie(path_stem: str | Path, snapshots: Sequence[dict[str, Any]], radii: np.ndarray, bond_rows: np.ndarray, bond_ids: np.ndarray,
                events: Sequence[BondBroken], curve: tuple[Any, Any], title: str = "", max_frames: int = 150, fps: int = 15, magnify: float = 10.0, platens: bool = True) -> Path:
    """Writes ``<stem>.mp4`` (H.264 through imageio-ffmpeg's own ffmpeg), or
    ``<stem>.gif`` through Pillow where MP4 cannot be written. ``bond_rows``
    (M, 2) grain rows and ``bond_ids`` (M,) of the bonds; ``curve``: (travel
    m, force N) arrays. Atomic: the
    file appears only once complete. ``platens``: draw the two horizontal
    platens (False for a test without them). Returns the path written."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    radii = np.asarray(radii)
    frames = list(_frames(snapshots, radii, bond_rows, bond_ids, events, curve, title, max_frames, magnify, platens))
    try:
        import imageio_ffmpeg

        target = stem.with_suffix(".mp4")
        h, w = frames[0].shape[:2]
        with atomic_target(target) as tmp:
            writer = imageio_ffmpeg.write_frames(str(tmp), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                                 macro_block_size=1, ffmpeg_log_level="error")
            writer.send(None)
            for f in frames:
                writer.send(np.ascontiguousarray(f))
            writer.close()
        return target
    except Exception:
        from PIL import Image

        target = stem.with_suffix(".gif")
        imgs = [Image.fromarray(f) for f in frames]
        with atomic_target(target) as tmp:
            imgs[0].save(tmp, format="GIF", save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
        return target
