"""The 2-D overlay of a video frame, drawn with Pillow on the rendered image.

The panel (time, speed-up, depth, the current, the waves' Hs and Tp, and the caller's lines)
on a dark backing, an arrow of the waves' orbital velocity at the leader (``[sea.waves]``),
each hull's name at its projected position, a scale bar measured at the leader's
distance, and the legend (hull colours, the reference, thrust arrows, the link's events,
a slack cable's swatch and the tension colour bar). :func:`project` maps world points to
the pixels of a rendered scene's camera.
"""

from __future__ import annotations

import math

import numpy as np

from lfmujoco import colours
from lfmujoco._mujoco import mujoco
from lfmujoco.render.painters import ARROW_AT_LIMIT, GHOST_ALPHA, LINK_DELIVERED, LINK_LOST, SEABED_Z, FramePainter

__all__ = ["Overlay", "project", "WAVE_ARROW_PER_MPS", "WAVE_ARROW"]

WAVE_ARROW_PER_MPS = 10.0  # m of arrow per m/s of orbital velocity: 0.2 m/s draws 2 m, about a hull and a half
WAVE_ARROW = (120, 220, 255)  # the orbital velocity's arrow, light cyan (the current's arrow is the painter's)


def project(points, scene: mujoco.MjvScene, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points (n, 3) in a rendered scene's first camera;
    NaN for points behind the camera."""
    cam = scene.camera[0]
    pos, forward, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
    right = np.cross(forward, up)
    rel = np.atleast_2d(np.asarray(points, dtype=float)) - pos
    x, y, z = rel @ right, rel @ up, rel @ forward
    out = np.full((len(rel), 2), np.nan)
    ahead = z > 1e-6
    if cam.orthographic:
        xn, yn = x, y
    else:
        xn = np.where(ahead, x / np.where(ahead, z, 1) * cam.frustum_near, np.nan)
        yn = np.where(ahead, y / np.where(ahead, z, 1) * cam.frustum_near, np.nan)
    half_h = (cam.frustum_top - cam.frustum_bottom) / 2
    mid = (cam.frustum_top + cam.frustum_bottom) / 2
    half_w = half_h * width / height  # mjv_updateScene sets the width from the aspect at render time
    u = (xn - cam.frustum_center) / half_w
    v = (yn - mid) / half_h
    out[:, 0] = (u + 1) / 2 * width
    out[:, 1] = (1 - v) / 2 * height
    if not cam.orthographic:
        out[~ahead] = np.nan
    return out


class Overlay:
    """The panel, the hull labels, the scale bar and the legend of one renderer's frames.

    Parameters
    ----------
    painter : FramePainter
        Of the frames: its hulls are labelled; the legend explains its paths, thrust
        arrows and cable colours.
    resolution : (int, int)
        Width, height in pixels: the fonts are sized to it.
    speedup : float
        Sim seconds per video second, shown in the panel.
    reference : bool
        Whether the reference path is drawn (the legend gets its row).
    """

    def __init__(self, painter: FramePainter, resolution, speedup: float, *, reference: bool):
        self.painter = painter
        self.resolution, self.speedup = tuple(resolution), float(speedup)
        self._reference = bool(reference)
        # Pillow's fonts and the legend, made at the first frame (the link's rows need to
        # know whether the link is drawn, which the recorder settles after making its renderer)
        self._font = None
        self._small = None
        self._style: dict = {}
        self._legend = None

    def draw(self, frame: np.ndarray, data, wall: float, extra: str, scene: mujoco.MjvScene, current,
             link: bool, waves=None) -> np.ndarray:
        """``frame`` (height, width, 3) uint8 of ``data``, rendered from ``scene``, with the overlay.

        ``wall``: s of wall time since recording started; ``extra``: more panel lines;
        ``current``: the sea current drawn (m/s, world); ``link``: whether the acoustic
        link is drawn (the legend, made at the first frame, explains it then); ``waves``: with
        ``[sea.waves]``, (Hs m, Tp s, the orbital velocity at the leader (3,) m/s, world), shown in
        the panel and as an arrow from the leader (:data:`WAVE_ARROW_PER_MPS`)."""
        from PIL import Image, ImageDraw, ImageFont  # Pillow only once a frame gets its overlay

        w, h = self.resolution
        pad = max(3, h // 100)
        if self._font is None:
            self._font = ImageFont.load_default(size=max(9, h // 34))
            self._small = ImageFont.load_default(size=max(8, h // 42))
            self._style = dict(stroke_width=max(1, h // 320), stroke_fill=(0, 0, 0))
            self._legend = self._make_legend(pad, link)
        img = Image.fromarray(frame)
        draw = ImageDraw.Draw(img, "RGBA")
        t = float(data.time)
        painter = self.painter
        lead = data.xpos[painter.bodies[0]]
        lines = [f"t = {t:6.1f} s   video x{self.speedup:g}   sim {t / wall:.0f}x real time" if wall > 0.5
                 else f"t = {t:6.1f} s   video x{self.speedup:g}",
                 f"depth {max(0.0, -lead[2]):.2f} m   seabed {lead[2] - SEABED_Z:.1f} m below"]
        speed = float(np.linalg.norm(current))
        if speed > 1e-9:
            lines.append(f"current {speed:.2f} m/s towards {math.degrees(math.atan2(current[1], current[0])):.0f} deg")
        if waves is not None:
            hs, tp, u = waves
            lines.append(f"waves Hs {hs:g} m  Tp {tp:g} s  orbital {float(np.linalg.norm(u)):.2f} m/s at the leader")
        if extra:
            lines += extra.splitlines()
        text = "\n".join(lines)
        box = draw.multiline_textbbox((pad, pad), text, font=self._font)
        draw.rectangle((box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad), fill=(0, 0, 0, 140))
        draw.multiline_text((pad, pad), text, fill=(255, 255, 255), font=self._font)
        # hull labels at their projected positions
        heads = np.array([data.xpos[b] + [0.0, 0.0, 0.6] for b in painter.bodies])
        for i, (name, (u, v)) in enumerate(zip(painter.hulls, project(heads, scene, w, h))):
            if np.isfinite(u) and 0 <= u < w and 0 <= v < h:
                colour = tuple(int(255 * c) for c in colours.hull_rgba(i)[:3])
                draw.text((u, v), name, fill=colour, font=self._small, anchor="mb", **self._style)
        if waves is not None:
            self._wave_arrow(draw, scene, lead, np.asarray(waves[2], dtype=float), w, h)
        self._scale_bar(draw, scene, lead, w, h, pad)
        if self._legend is not None:
            img.paste(self._legend, (pad, h - pad - self._legend.height), self._legend)
        return np.asarray(img)

    def _wave_arrow(self, draw, scene, at, u, w, h) -> None:
        """The orbital velocity ``u`` (m/s, world) as an arrow from the leader, projected."""
        ends = project(np.array([at, at + WAVE_ARROW_PER_MPS * u]), scene, w, h)
        if not np.all(np.isfinite(ends)) or np.linalg.norm(ends[1] - ends[0]) < 2.0:
            return
        (x0, y0), (x1, y1) = ends
        width = max(2, h // 160)
        draw.line((x0, y0, x1, y1), fill=WAVE_ARROW, width=width)
        back = math.atan2(y0 - y1, x0 - x1)
        head = max(6.0, h / 50)
        for turn in (-0.45, 0.45):
            draw.line((x1, y1, x1 + head * math.cos(back + turn), y1 + head * math.sin(back + turn)),
                      fill=WAVE_ARROW, width=width)

    def _scale_bar(self, draw, scene, at, w, h, pad) -> None:
        """A bar of a round length in metres, measured at the leader's distance."""
        right = np.cross(np.array(scene.camera[0].forward), np.array(scene.camera[0].up))
        ends = project(np.array([at, at + right]), scene, w, h)
        px_per_m = float(np.linalg.norm(ends[1] - ends[0])) if np.all(np.isfinite(ends)) else 0.0
        if px_per_m <= 0:
            return
        metres = next((m for m in (1, 2, 5, 10, 20, 50) if m * px_per_m >= w / 8), 50)
        length = metres * px_per_m
        x1, y = w - pad - 2, h - pad - 4
        x0 = x1 - length
        draw.rectangle((x0 - pad, y - 16 - pad, x1 + pad, y + pad), fill=(0, 0, 0, 120))
        draw.line((x0, y, x1, y), fill=(255, 255, 255), width=3)
        draw.line((x0, y - 5, x0, y + 1), fill=(255, 255, 255), width=2)
        draw.line((x1, y - 5, x1, y + 1), fill=(255, 255, 255), width=2)
        draw.text(((x0 + x1) / 2, y - 4), f"{metres} m (at the leader)", fill=(255, 255, 255), font=self._small,
                  anchor="mb")

    def _make_legend(self, pad: int, link: bool):
        """Hull colours, the reference, thrust arrows and the cables' colours (a slack
        cable's swatch, then the tension colour bar), as RGBA."""
        from PIL import Image, ImageDraw  # Pillow only once a frame gets its overlay

        p = self.painter
        rows = [(n, p.paths[i].rgba) for i, n in enumerate(p.path_labels)]
        if self._reference:
            rows.insert(0, ("reference", colours.REFERENCE))
        one_limit = bool(np.all(p.limits == p.thrust_limit))  # else each thruster's own (library vehicles)
        rows += [(f"thrust, {ARROW_AT_LIMIT:g} m = {p.thrust_limit:g} N" if one_limit
                  else f"thrust, {ARROW_AT_LIMIT:g} m = its limit", colours.THRUST),
                 ("thrust at limit", colours.THRUST_SATURATED)]
        if link:
            rows += [("belief of the hull followed", colours.hull_rgba(0)[:3] + (GHOST_ALPHA,)),
                     ("message delivered", LINK_DELIVERED), ("message lost", LINK_LOST)]
        line = self._small.size + pad
        swatch = 3 * pad + 8
        bar = p.payload
        label_w = max(int(self._small.getlength(n)) for n, _ in rows)
        scale_label = f"cable 0-{p.tension_scale:.0f} N"
        # the slack swatch as wide as its word: on the bar's row, not a row of its own (at a
        # small resolution each row takes a tenth of the frame)
        slack_w = int(self._small.getlength("slack")) if bar else 0
        width = swatch + pad + max(label_w, int(self._small.getlength(scale_label)) if bar else 0) + 3 * pad
        if bar:
            width = max(width, slack_w + int(self._small.getlength(scale_label)) + 4 * pad)
        height = line * len(rows) + (2 * line if bar else 0) + pad
        legend = Image.new("RGBA", (width, height), (0, 0, 0, 130))
        draw = ImageDraw.Draw(legend)
        for i, (name, rgba) in enumerate(rows):
            colour = tuple(int(255 * c) for c in rgba[:3])
            y = pad // 2 + i * line + line // 2
            draw.line([(pad, y), (pad + swatch, y)], fill=colour, width=3)
            draw.text((2 * pad + swatch, y), name, fill=(255, 255, 255), font=self._small, anchor="lm")
        if bar:
            y0 = pad // 2 + len(rows) * line + 2
            draw.rectangle([(pad, y0), (pad + slack_w - 1, y0 + line // 2)],
                           fill=tuple(int(255 * v) for v in colours.CABLE_SLACK[:3]))
            draw.text((pad, y0 + line // 2 + 1), "slack", fill=(255, 255, 255), font=self._small)
            x0 = 2 * pad + slack_w  # the tension bar, from a taut cable's light grey on
            n = width - pad - x0
            for x in range(n):
                c = colours.tension_rgba(x / max(1, n - 1))
                draw.line([(x0 + x, y0), (x0 + x, y0 + line // 2)], fill=tuple(int(255 * v) for v in c[:3]))
            draw.text((x0, y0 + line // 2 + 1), scale_label, fill=(255, 255, 255), font=self._small)
        return legend
