"""Moving pictures of a run: the body drawn as its links in the plane, frame by frame.

A frame shows the links as segments coloured by their leg force (or with an arrow each), the
joints, the head, the head's recent trail, a grid in model units and the time.  Frames are
drawn with Pillow on a fixed palette and written one at a time: as a GIF by Pillow, or as an
MP4 by an ffmpeg (the ``imageio-ffmpeg`` wheel's, or one on ``PATH``), so that memory does not
grow with the length of the run.  Pillow and ffmpeg are looked for only when a frame is drawn
or a file written.

A frame shows the run's own samples, not an interpolation: the frame at time ``t`` draws the
last sample at or before ``t``, and says its time.
"""

from dataclasses import dataclass
import math
from pathlib import Path
import shutil
import subprocess

import numpy as np

from multileg_ros.core import model

__all__ = ['AnimationError', 'BodyAnimation', 'Frame', 'FORCE_STYLES', 'View',
           'find_ffmpeg', 'FFMPEG_HINT']

FORCE_STYLES = ('colour', 'arrow', 'none')
FFMPEG_HINT = ('MP4 needs ffmpeg: pip install imageio-ffmpeg, or install ffmpeg (apt install '
               'ffmpeg, rosdep key ffmpeg); or write a .gif')

# Palette indices.  The force colours follow, FORCE_SHADES of them, from most negative to most
# positive (a blue-white-red ramp).
BACKGROUND, GRID, TEXT, TRAIL, JOINT, HEAD, LINK, ARROW = range(8)
_FIXED_COLOURS = ((255, 255, 255), (226, 226, 226), (20, 20, 20), (70, 130, 180),
                  (60, 60, 60), (0, 0, 0), (128, 128, 128), (20, 110, 40))
FORCE_SHADES = 64
_FIRST_SHADE = len(_FIXED_COLOURS)
_RAMP = np.array([(59, 76, 192), (221, 221, 221), (180, 4, 38)], dtype=float)


class AnimationError(ValueError):
    """A run that cannot be drawn or a file that cannot be written; the message says why."""


def _palette():
    """The 256-colour palette as 768 bytes: the fixed colours, then the force ramp."""
    shade = np.linspace(0.0, 2.0, FORCE_SHADES)
    low = np.minimum(shade.astype(int), 1)
    fraction = (shade - low)[:, None]
    ramp = _RAMP[low] * (1.0 - fraction) + _RAMP[low + 1] * fraction
    colours = np.zeros((256, 3), dtype=np.uint8)
    colours[:_FIRST_SHADE] = _FIXED_COLOURS
    colours[_FIRST_SHADE:_FIRST_SHADE + FORCE_SHADES] = np.rint(ramp)
    return colours.tobytes()


@dataclass(frozen=True)
class View:
    """Where the world is in the picture: ``centre`` [model units] is drawn at the middle of
    a ``width`` x ``height`` pixel frame, ``scale`` pixels per model unit, y up."""

    centre: tuple
    scale: float
    width: int
    height: int

    def to_pixels(self, points):
        """Pixel coordinates ``(column, row)`` of world points ``(..., 2)``."""
        points = np.asarray(points, dtype=float)
        column = self.width / 2.0 + (points[..., 0] - self.centre[0]) * self.scale
        row = self.height / 2.0 - (points[..., 1] - self.centre[1]) * self.scale
        return np.stack((column, row), axis=-1)

    def to_world(self, pixels):
        """World points of pixel coordinates: the inverse of :meth:`to_pixels`."""
        pixels = np.asarray(pixels, dtype=float)
        x = self.centre[0] + (pixels[..., 0] - self.width / 2.0) / self.scale
        y = self.centre[1] - (pixels[..., 1] - self.height / 2.0) / self.scale
        return np.stack((x, y), axis=-1)


@dataclass
class Frame:
    """One drawn frame.

    Attributes
    ----------
    time : float
        Time of the sample drawn [model time units].
    sample : int
        Its index in the run.
    image : PIL.Image.Image
        The picture, palette mode.
    view : View
        The world-to-pixel mapping it was drawn with.
    segments : ndarray, shape (N, 2, 2)
        The links as drawn: front and rear end of each, in pixels.
    """

    time: float
    sample: int
    image: object
    view: View
    segments: np.ndarray


def _grid_spacing(span):
    """A 1-2-5 spacing [model units] giving about eight grid lines across ``span``."""
    raw = span / 8.0
    decade = 10.0 ** math.floor(math.log10(raw))
    return next(step * decade for step in (1.0, 2.0, 5.0, 10.0) if step * decade >= raw)


class BodyAnimation:
    """The frames of a run, from ``start`` to ``end`` at ``fps`` frames per model time unit.

    Parameters
    ----------
    run : multileg_ros.core.results.SimulationResult
        Offline or read from a bag.
    fps : float
        Frames per unit of model time: at 20, a 60 s window is 1200 frames.
    start, end : float, optional
        The time window (default: the whole run).
    follow : bool
        Keep the body in the middle of the frame (default), or draw every frame in one fixed
        frame that holds the whole window.
    size : tuple of int
        Frame width and height [pixels].
    trail : float
        Seconds of the head's path drawn behind it (0: none).
    forces : {'colour', 'arrow', 'none'}
        How each link's leg force is shown: the link's colour on a blue (pulling back) to red
        (pushing forward) ramp, an arrow along the link, or not at all.
    """

    def __init__(self, run, fps=20.0, start=None, end=None, follow=True, size=(640, 480),
                 trail=20.0, forces='colour'):
        if not (fps > 0 and math.isfinite(fps)):
            raise AnimationError(f'frame rate must be positive, got {fps}')
        if forces not in FORCE_STYLES:
            raise AnimationError(f'forces must be one of {", ".join(FORCE_STYLES)}, '
                                 f'got {forces!r}')
        width, height = size
        if width < 64 or height < 64:
            raise AnimationError(f'a frame of {width}x{height} pixels is too small '
                                 '(64x64 at least)')
        times = np.asarray(run.time, dtype=float)
        start = times[0] if start is None else float(start)
        end = times[-1] if end is None else float(end)
        if end < start:
            raise AnimationError(f'the window ends ({end:g}) before it starts ({start:g})')
        count = int(math.floor((end - start) * fps + 1e-9)) + 1
        self.run = run
        self.fps = float(fps)
        self.frame_times = start + np.arange(count) / self.fps
        self.samples = run.sample_indices(self.frame_times)
        self.size = (int(width), int(height))
        self.trail = float(trail)
        self.forces = forces if run.forces is not None else 'none'
        self.label = run.label
        self.points = model.link_endpoints(run.q, run.params)
        link_length = run.params.link_length
        body_length = run.params.n_links * link_length
        if follow:
            span = 1.6 * body_length
            self._fixed_view = None
        else:
            drawn = self.points[self.samples[0]:self.samples[-1] + 1].reshape(-1, 2)
            low, high = drawn.min(axis=0), drawn.max(axis=0)
            span = max(high[0] - low[0], (high[1] - low[1]) * width / height, link_length)
            span *= 1.1
            self._fixed_view = View(tuple((low + high) / 2.0), width / span, *self.size)
        self.scale = width / span
        self.grid_spacing = _grid_spacing(span)
        self.line_width = max(2, int(round(0.12 * link_length * self.scale)))
        finite = np.abs(run.forces[np.isfinite(run.forces)]) if run.forces is not None else ()
        self.force_range = float(np.max(finite)) if len(finite) else 0.0
        self._palette = _palette()
        self._font = None
        self._labels = None

    def __len__(self):
        return len(self.frame_times)

    def view_at(self, sample):
        """The view of the frame that draws ``sample``."""
        if self._fixed_view is not None:
            return self._fixed_view
        return View(tuple(self.points[sample].mean(axis=0)), self.scale, *self.size)

    def frame(self, index):
        """Draw frame ``index`` (0 ... len - 1)."""
        from PIL import Image, ImageDraw, ImageFont
        if self._font is None:
            self._font = ImageFont.load_default()
            self._labels = self._static_labels()
        sample = int(self.samples[index])
        view = self.view_at(sample)
        image = Image.new('P', self.size, BACKGROUND)
        image.putpalette(self._palette)
        draw = ImageDraw.Draw(image)
        draw.font = self._font
        self._draw_grid(draw, view)
        self._draw_trail(draw, view, sample)
        pixels = view.to_pixels(self.points[sample])
        segments = np.stack((pixels[:-1], pixels[1:]), axis=1)
        colours = self._link_colours(sample)
        for (front, rear), colour in zip(segments, colours):
            draw.line((tuple(front), tuple(rear)), fill=int(colour), width=self.line_width)
        radius = max(1.5, self.line_width * 0.6)
        for column, row in pixels[1:-1]:
            draw.ellipse((column - radius, row - radius, column + radius, row + radius),
                         fill=JOINT)
        if self.forces == 'arrow':
            self._draw_arrows(draw, sample, view)
        column, row = pixels[0]
        radius *= 1.8
        draw.ellipse((column - radius, row - radius, column + radius, row + radius), fill=HEAD)
        time = float(self.run.time[sample])
        draw.text((8, 6), f't = {time:.2f}', fill=TEXT)
        for corner, label in self._labels.items():
            image.paste(label, corner)
        return Frame(time, sample, image, view, segments)

    def _static_labels(self):
        """The texts every frame shows, drawn once: ``{top-left corner: image}``."""
        from PIL import Image, ImageDraw
        legend = self.label
        if self.forces != 'none':
            legend += f'   force {-self.force_range:.3g} ... {self.force_range:.3g}'
        plural = 's' if self.grid_spacing != 1 else ''
        grid = f'grid {self.grid_spacing:g} link length{plural}'
        labels = {}
        for text, at_right, at_bottom in ((legend, False, True), (grid, True, False)):
            # Measured as drawn on a palette image (without anti-aliasing, a little wider).
            measure = ImageDraw.Draw(Image.new('P', (1, 1)))
            left, top, right, bottom = measure.textbbox((0, 0), text, font=self._font)
            label = Image.new('P', (right - left + 2, bottom - top + 2), BACKGROUND)
            label.putpalette(self._palette)
            ImageDraw.Draw(label).text((1 - left, 1 - top), text, fill=TEXT, font=self._font)
            column = self.size[0] - 8 - label.width if at_right else 8
            row = self.size[1] - 8 - label.height if at_bottom else 8
            labels[(column, row)] = label
        return labels

    def frames(self):
        """Every frame in order."""
        for index in range(len(self)):
            yield self.frame(index)

    def _link_colours(self, sample):
        if self.forces != 'colour' or self.force_range == 0.0:
            return np.full(self.run.params.n_links, LINK)
        forces = np.nan_to_num(self.run.forces[sample])
        shade = np.rint((forces / self.force_range + 1.0) / 2.0 * (FORCE_SHADES - 1))
        return _FIRST_SHADE + np.clip(shade, 0, FORCE_SHADES - 1).astype(int)

    def _draw_grid(self, draw, view):
        width, height = self.size
        corners = view.to_world(np.array([(0.0, height), (width, 0.0)]))
        spacing = self.grid_spacing
        for x in np.arange(math.ceil(corners[0, 0] / spacing), corners[1, 0] / spacing) * spacing:
            column = view.to_pixels((x, 0.0))[0]
            draw.line(((column, 0), (column, height)), fill=GRID)
        for y in np.arange(math.ceil(corners[0, 1] / spacing), corners[1, 1] / spacing) * spacing:
            row = view.to_pixels((0.0, y))[1]
            draw.line(((0, row), (width, row)), fill=GRID)

    def _draw_trail(self, draw, view, sample):
        if self.trail <= 0.0:
            return
        times = self.run.time
        first = int(np.searchsorted(times, times[sample] - self.trail))
        head = self.run.q[first:sample + 1, :2]
        # Beyond a thousand points the trail is thinned; its newest point is kept.
        head = head[::-1][::max(1, len(head) // 1000)][::-1]
        if len(head) > 1:
            draw.line(view.to_pixels(head).ravel().tolist(), fill=TRAIL, width=2)

    def _draw_arrows(self, draw, sample, view):
        if self.force_range == 0.0:
            return
        q = self.run.q[sample]
        axis = np.stack((np.cos(q[2:]), np.sin(q[2:])), axis=-1)
        # Beside its link (on the link's left), since the force acts along it.
        lateral = np.stack((-axis[:, 1], axis[:, 0]), axis=-1)
        centres = (0.5 * (self.points[sample][:-1] + self.points[sample][1:])
                   + 0.3 * self.run.params.link_length * lateral)
        length = 0.8 * self.run.params.link_length / self.force_range
        tips = centres + axis * (np.nan_to_num(self.run.forces[sample]) * length)[:, None]
        for centre, tip in zip(view.to_pixels(centres), view.to_pixels(tips)):
            draw.line((tuple(centre), tuple(tip)), fill=ARROW, width=2)
            draw.ellipse((tip[0] - 2.5, tip[1] - 2.5, tip[0] + 2.5, tip[1] + 2.5), fill=ARROW)

    def save(self, path, progress=None):
        """Write every frame to ``path``: a ``.gif`` or an ``.mp4``.

        Parameters
        ----------
        progress : callable, optional
            ``progress(frames_written, frames_total)``, after each frame.

        Returns
        -------
        pathlib.Path
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in ('.gif', '.mp4'):
            raise AnimationError(f'{path}: write a .gif or an .mp4')
        writer = (_GifWriter(path, self.fps) if suffix == '.gif'
                  else _Mp4Writer(path, self.size, self.fps))
        total = len(self)
        try:
            for written, frame in enumerate(self.frames(), start=1):
                writer.write(frame.image)
                if progress is not None:
                    progress(written, total)
        except BaseException:
            writer.abort()
            raise
        writer.close()
        return path


class _GifWriter:
    """A GIF written frame by frame on one global palette (Pillow's own multi-frame writer
    keeps every frame until the end)."""

    def __init__(self, path, fps):
        try:
            self.stream = open(path, 'wb')
        except OSError as error:
            raise AnimationError(f'cannot write {path}: {error.strerror}') from None
        self.path = path
        # GIF delays are whole hundredths of a second.
        self.duration_ms = 10 * max(1, round(100.0 / fps))
        self.started = False

    def write(self, image):
        from PIL import GifImagePlugin
        if not self.started:
            header, _ = GifImagePlugin.getheader(image, None, {'loop': 0, 'optimize': False})
            self.stream.write(b''.join(header))
            self.started = True
        self.stream.write(b''.join(GifImagePlugin.getdata(image, (0, 0),
                                                          duration=self.duration_ms)))

    def close(self):
        self.stream.write(b';')
        self.stream.close()

    def abort(self):
        self.stream.close()
        self.path.unlink(missing_ok=True)


def find_ffmpeg():
    """The ffmpeg executable: imageio-ffmpeg's (its own binary, or the one it finds), else
    ``ffmpeg`` on ``PATH``; ``None`` when there is none."""
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return shutil.which('ffmpeg')


class _Mp4Writer:
    """An H.264 MP4 from RGB frames piped to ffmpeg."""

    def __init__(self, path, size, fps):
        executable = find_ffmpeg()
        if executable is None:
            raise AnimationError(FFMPEG_HINT)
        width, height = size
        self.path = path
        self.process = subprocess.Popen(
            [executable, '-y', '-loglevel', 'error', '-f', 'rawvideo', '-pix_fmt', 'rgb24',
             '-s', f'{width}x{height}', '-r', f'{fps:g}', '-i', '-', '-an',
             '-vcodec', 'libx264', '-pix_fmt', 'yuv420p',
             # yuv420p needs even sides.
             '-vf', 'pad=ceil(iw/2)*2:ceil(ih/2)*2', str(path)],
            stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def write(self, image):
        try:
            self.process.stdin.write(image.convert('RGB').tobytes())
        except BrokenPipeError:
            self._fail()

    def close(self):
        self.process.stdin.close()
        if self.process.wait() != 0:
            self._fail()

    def abort(self):
        self.process.kill()
        self.process.wait()
        self.path.unlink(missing_ok=True)

    def _fail(self):
        try:
            self.process.stdin.close()
        except BrokenPipeError:
            pass
        message = self.process.stderr.read().decode(errors='replace').strip().splitlines()
        self.process.wait()
        raise AnimationError(f'ffmpeg could not write {self.path}: '
                             + (message[-1] if message else f'exit {self.process.returncode}'))
