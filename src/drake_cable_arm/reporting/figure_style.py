"""How every figure looks: a journal style, one colour and dash per controller, saving.

Colours: a controller's ``ControllerSpec.color`` when it sets one (the built-ins do); else one
picked from a palette that no registered controller uses, by a CRC-32 of its name, so a
plug-in keeps its colour from run to run and figure to figure and never takes a built-in's.
Dashes are distinct as well, so that a greyscale print still tells the curves apart.
"""

import io
import zlib
from contextlib import contextmanager

import matplotlib

from ..errors import ConfigError

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.layout_engine import PlaceHolderLayoutEngine  # noqa: E402

from ..controllers import CONTROLLERS, find_spec  # noqa: E402
from ..files import atomic_write  # noqa: E402

FORMATS = ("png", "svg", "pdf")
DEFAULT_DPI = 300  # raster output (png); svg and pdf are vector and ignore it
WIDTH_IN = 7.0  # a two-column journal page
ROW_IN = 1.75  # per joint
HEADER_IN = 0.75  # title and legend

# Colour-blind-safe, print-safe colours (Tableau 10) that the built-ins do not use, in the
# order a plug-in's hash indexes them.
PLUGIN_PALETTE = (
    "tab:purple",
    "tab:orange",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
    "#1b9e77",
    "#7570b3",
    "#e7298a",
)
BUILTIN_DASHES = {"cnftsm_sta": "-", "sm_sta": "--", "nftsm_fast": "-."}
PLUGIN_DASHES = ("-", (0, (5, 1.5)), (0, (3, 1, 1, 1)), (0, (1, 1)), (0, (5, 1, 1, 1, 1, 1)))
REFERENCE_STYLE = dict(color="black", ls=(0, (2, 1.5)), lw=1.0)

STYLE = {
    "font.family": "serif",
    "font.serif": ["STIXGeneral", "DejaVu Serif"],
    "mathtext.fontset": "stix",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "figure.titlesize": 9,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.0,
    "grid.linewidth": 0.4,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "legend.frameon": False,
    "savefig.bbox": "standard",  # the page as laid out (figure_panels.fit_panels): one draw
    "savefig.pad_inches": 0.03,
    "svg.hashsalt": "drake-cable-arm",
}


@contextmanager
def journal_style():
    with plt.rc_context(STYLE):
        yield


def _stable_index(name, size):
    return zlib.crc32(name.encode("utf-8")) % size


def controller_styles(names, registry=None):
    """{name: (label, colour, dash)} for the controllers of one figure.

    A registered colour is kept; the others come from PLUGIN_PALETTE minus every registered
    colour, at the CRC-32 of the name, stepping to the next free one if another controller of
    this figure already has it.
    """
    registry = CONTROLLERS if registry is None else registry
    taken = {getattr(s, "color", None) for s in registry.values()} - {None}
    free = [c for c in PLUGIN_PALETTE if c not in taken] or list(PLUGIN_PALETTE)
    used, styles = set(), {}
    for name in names:
        # A plug-in's spec: this process resolved its reference (reproduce's figure workers
        # resolve them first), or it is installed.
        spec = find_spec(name) if registry is CONTROLLERS else registry.get(name)
        label = getattr(spec, "title", None) or name
        color = getattr(spec, "color", None)
        if color is None:
            i = _stable_index(name, len(free))
            for step in range(len(free)):
                color = free[(i + step) % len(free)]
                if color not in used:
                    break
        used.add(color)
        dash = BUILTIN_DASHES.get(name) or PLUGIN_DASHES[_stable_index(name, len(PLUGIN_DASHES))]
        styles[name] = (label, color, dash)
    return styles


def check_format(fmt, dpi):
    """ValueError unless ``fmt`` is one of FORMATS and ``dpi`` a number in [50, 1200]."""
    if fmt not in FORMATS:
        raise ConfigError(
            f"figure format = {fmt!r} is unknown: choose one of {', '.join(FORMATS)}",
            path="figure_format",
        )
    if not isinstance(dpi, (int, float)) or not 50 <= dpi <= 1200:
        raise ConfigError(f"dpi = {dpi!r} is outside the allowed range [50, 1200]", path="dpi")


def save(fig, path, fmt="png", dpi=DEFAULT_DPI, tight=False):
    """Writes ``fig`` to ``path`` atomically in ``fmt`` at ``dpi`` and closes it (``tight``:
    the bounding box of what is drawn, a legend outside the axes included). A png is stored
    with a palette of 256 colours (``palette_png``): line figures look the same at a third of
    the bytes. The figure is drawn once (``one_draw``)."""
    meta = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt, {})  # same bytes
    try:
        box = one_draw(fig, tight)
        how = dict(dpi=dpi, format=fmt, metadata=meta, **({"bbox_inches": box} if box else {}))
        if fmt == "png":
            buffer = io.BytesIO()
            # Stored uncompressed: palette_png decodes it and encodes the palette image.
            fig.savefig(buffer, **how, pil_kwargs={"compress_level": 0})
            data = palette_png(buffer.getvalue())
            atomic_write(path, lambda f: f.write(data), binary=True)
        else:
            atomic_write(path, lambda f: fig.savefig(f, **how), binary=True)
    finally:
        plt.close(fig)
    return path


def one_draw(fig, tight=False):
    """Makes the saving of ``fig`` draw it once: its layout engine (constrained, or what
    tight_layout left) is run here, once, and removed, so that savefig neither lays the
    figure out at each draw nor draws it first to do so; with ``tight``, returns the bounding
    box (inches) of what is drawn, padded by savefig.pad_inches, that savefig would otherwise
    measure by drawing the figure an extra time."""
    engine = fig.get_layout_engine()
    if engine is not None:
        if not isinstance(engine, PlaceHolderLayoutEngine):
            engine.execute(fig)
        fig.set_layout_engine(None)
    if not tight:
        return None
    return fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])


# zlib level of the palette PNG: measured on the default study's 22 figures at 300 dpi,
# optimize (level 9) takes 7.8 s of CPU for 4.50 MB, level 8 3.0 s for 4.67 MB, 7 1.1 s for
# 4.90 MB, 6 0.85 s for 4.98 MB.
PNG_LEVEL = 7


def palette_png(data: bytes) -> bytes:
    """The PNG ``data`` re-encoded with a 256-colour palette (median cut, no dithering: the
    same image, deterministic bytes); measured on the default study's 22 figures: 7.2 MB as
    drawn, 2.6 MB so."""
    from PIL import Image

    image = Image.open(io.BytesIO(data)).convert("RGB")
    quantised = image.quantize(
        colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )
    out = io.BytesIO()
    dpi = image.info.get("dpi", (DEFAULT_DPI,) * 2)
    quantised.save(out, format="PNG", compress_level=PNG_LEVEL, dpi=dpi)
    return out.getvalue()
