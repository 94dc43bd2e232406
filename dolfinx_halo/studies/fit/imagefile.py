"""Microscope images read: TIFF (tifffile; multi-page z-stacks; the pixel size from OME's
PhysicalSizeX or ImageJ's resolution and unit) and PNG (Pillow)."""

import os
import re
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Image:
    """An image's pixels ((ny, nx), or (nz, ny, nx) for a stack), its pixel size in
    micrometres (None: not in the file), the detector's maximum (integer pixels; None for
    floats) and its name."""

    pixels: np.ndarray
    pixel_um: float | None
    maximum: float | None
    name: str



def read_image(path) -> Image:
    """The Image in ``path`` (.tif/.tiff: tifffile, the pixel size from OME's PhysicalSizeX or
    ImageJ's resolution and unit; .png: Pillow, no pixel size). ValueError (one line) for a
    file that cannot be read or is not one channel of 2D or 3D pixels."""
    name = os.path.basename(str(path))
    suffix = name.lower().rsplit(".", 1)[-1]
    try:
        if suffix in ("tif", "tiff"):
            pixels, pixel_um = _read_tiff(path)
        elif suffix == "png":
            from PIL import Image as PILImage

            with PILImage.open(path) as im:
                pixels, pixel_um = np.asarray(im), None
                if pixels.ndim == 3:  # RGB(A): the mean of the colour channels
                    pixels = pixels[..., :3].mean(axis=-1) if pixels.shape[-1] >= 3 else pixels[..., 0]
        else:
            raise ValueError(f"{name}: not an image this reads (.tif, .tiff or .png)")
    except (OSError, SyntaxError) as err:
        raise ValueError(f"cannot read the image {path}: {getattr(err, 'strerror', None) or err}") from None
    if pixels.ndim not in (2, 3) or min(pixels.shape[-2:]) < 8:
        raise ValueError(f"{name}: pixels of shape {pixels.shape}: one channel of 2D pixels or a z-stack expected")
    maximum = float(np.iinfo(pixels.dtype).max) if np.issubdtype(pixels.dtype, np.integer) else None
    return Image(pixels=np.asarray(pixels, dtype=float), pixel_um=pixel_um, maximum=maximum, name=name)


def _read_tiff(path) -> tuple[np.ndarray, float | None]:
    import tifffile

    try:
        opened = tifffile.TiffFile(path)
    except tifffile.TiffFileError as err:
        raise ValueError(f"{os.path.basename(str(path))}: not a TIFF this reads ({err})") from None
    with opened as tif:
        pixels = tif.series[0].asarray()
        pixel_um = None
        tags = getattr(tif.pages[0], "tags", {})  # (a TiffFrame has none)
        ome = tif.ome_metadata
        if ome:
            size = re.search(r'PhysicalSizeX="([^"]+)"', ome)
            unit = re.search(r'PhysicalSizeXUnit="([^"]+)"', ome)
            scale = {"µm": 1.0, "um": 1.0, "nm": 1e-3, "mm": 1e3}.get(unit.group(1) if unit else "µm")
            pixel_um = float(size.group(1)) * scale if size and scale else None
        elif tif.is_imagej or "XResolution" in tags:
            named = str((tif.imagej_metadata or {}).get("unit", "")).replace("\\u00B5", "µ")
            scale = {"micron": 1.0, "um": 1.0, "µm": 1.0, "nm": 1e-3, "mm": 1e3}.get(named)
            tag = tags.get("XResolution")
            if tag is not None and scale is not None:
                num, den = tag.value
                pixel_um = scale * den / num if num else None
    return pixels, pixel_um
