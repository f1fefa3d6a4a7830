"""Image loading: the resized image keeps the geometry the scaled intrinsics assume (u' = u W'/W, v' = v H'/H)."""

import numpy as np
import pytest
from PIL import Image

from vad.data.images import load_image


def _centroid(profile: np.ndarray) -> float:
    centres = np.arange(len(profile)) + 0.5
    return float((profile * centres).sum() / profile.sum())


@pytest.mark.parametrize("size", [(160, 96), (640, 360), (200, 112), (100, 56)])
def test_resized_jpeg_keeps_the_scaled_pixel_geometry(tmp_path, size):
    """A 1600 x 900 JPEG (nuScenes' size) with a bright row band centred at v = 820 and a column band at
    u = 1440. At 160 x 96 the JPEG is decoded at 1/8 scale into 200 x 113 pixels of which only 112.5 hold the
    image: resizing all 113 rows put the band 0.4 px too high, off the intrinsics scaled by 96 / 900."""
    a = np.zeros((900, 1600, 3), np.uint8)
    a[780:860] = 255
    a[:, 1400:1480] = 255
    path = tmp_path / "band.jpg"
    Image.fromarray(a).save(path, quality=95)
    w, h = size
    img = load_image(path, size)[0].numpy()  # red channel (H, W)
    assert img.shape == (h, w)
    v = _centroid(img[:, : w // 2].mean(1))  # rows, left of the column band
    u = _centroid(np.where(np.arange(w) > 0.8 * w, img[: h // 3].mean(0), 0.0))  # columns, above the row band
    assert v == pytest.approx(820 * h / 900, abs=0.02)
    assert u == pytest.approx(1440 * w / 1600, abs=0.02)


def test_an_image_claiming_a_huge_size_is_a_clear_error(tmp_path):
    """A decompression bomb (a few hundred bytes claiming 900 Mpx) is refused by PIL; the error names the file."""
    import struct
    import zlib

    from vad.data.record import RecordFormatError

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    path = tmp_path / "bomb.jpg"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 30000, 30000, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\0" * 100)) + chunk(b"IEND", b""))
    with pytest.raises(RecordFormatError, match="bomb.jpg: not a readable image"):
        load_image(path, (320, 180))
