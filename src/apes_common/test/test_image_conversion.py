"""sensor_msgs/Image <-> numpy for every supported encoding, padding and byte order."""

import numpy as np
import pytest

from apes_common.image_conversion import (
    ENCODINGS,
    ImageEncodingError,
    ImageFields,
    image_to_numpy,
    numpy_to_image,
    to_rgb8,
)

RNG = np.random.default_rng(7)


def _sample(encoding, h=5, w=7):
    dtype, channels = ENCODINGS[encoding]
    shape = (h, w, 3) if channels == 3 else (h, w)
    if dtype.kind == "f":
        return RNG.normal(size=shape).astype(dtype)
    return RNG.integers(0, np.iinfo(dtype).max, size=shape, endpoint=True).astype(dtype)


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
@pytest.mark.parametrize("pad", [0, 3, 16])
@pytest.mark.parametrize("bigendian", [False, True])
def test_round_trip_every_encoding(encoding, pad, bigendian):
    arr = _sample(encoding)
    dtype, channels = ENCODINGS[encoding]
    row = arr.shape[1] * channels * dtype.itemsize
    msg = numpy_to_image(arr, encoding, step=row + pad, bigendian=bigendian)
    assert msg.step == row + pad and len(msg.data) == msg.step * msg.height
    out = image_to_numpy(msg)
    assert out.dtype == dtype and out.shape == arr.shape
    np.testing.assert_array_equal(out, arr)


def test_big_endian_16_bit_is_read_by_byte_order():
    # 0x0102 stored big-endian is bytes 01 02; little-endian reading would give 0x0201.
    msg = ImageFields(height=1, width=2, encoding="mono16", is_bigendian=1, step=4, data=bytes([1, 2, 0, 5]))
    np.testing.assert_array_equal(image_to_numpy(msg), [[0x0102, 0x0005]])
    msg.is_bigendian = 0
    np.testing.assert_array_equal(image_to_numpy(msg), [[0x0201, 0x0500]])


def test_step_padding_bytes_are_dropped():
    data = bytes([1, 2, 3, 99, 4, 5, 6, 99])  # two rows of 3 mono8 pixels, each padded by one byte
    msg = ImageFields(height=2, width=3, encoding="mono8", is_bigendian=0, step=4, data=data)
    np.testing.assert_array_equal(image_to_numpy(msg), [[1, 2, 3], [4, 5, 6]])


def test_bgr8_becomes_rgb():
    arr = _sample("rgb8")
    msg = numpy_to_image(arr[:, :, ::-1], "bgr8")
    np.testing.assert_array_equal(to_rgb8(msg), arr)
    with pytest.raises(ImageEncodingError, match="colour"):
        to_rgb8(numpy_to_image(_sample("mono8"), "mono8"))


@pytest.mark.parametrize(
    "fields,match",
    [
        (dict(encoding="yuv422"), "unsupported image encoding 'yuv422'"),
        (dict(data=b"\x00" * 4), "shorter than step.height"),
        (dict(step=2), "step 2 is shorter than a row"),
        (dict(height=0, data=b""), "empty image"),
    ],
)
def test_bad_images_raise_one_clear_error(fields, match):
    base = dict(height=2, width=3, encoding="mono8", is_bigendian=0, step=3, data=b"\x00" * 6)
    base.update(fields)
    with pytest.raises(ImageEncodingError, match=match) as err:
        image_to_numpy(ImageFields(**base))
    assert "\n" not in str(err.value)


def test_array_shape_must_fit_the_encoding():
    with pytest.raises(ImageEncodingError):
        numpy_to_image(np.zeros((4, 4)), "rgb8")


def test_paste_mask_places_a_bbox_crop_and_drops_what_lies_beyond():
    from apes_common.image_conversion import paste_mask

    crop = np.array([[1, 0, 1], [1, 1, 0]], dtype=bool)
    full = paste_mask(crop, 2, 1, (4, 6))
    want = np.zeros((4, 6), dtype=bool)
    want[1:3, 2:5] = crop
    np.testing.assert_array_equal(full, want)
    np.testing.assert_array_equal(paste_mask(crop, 4, 3, (4, 6))[3, 4:], crop[0, :2])  # clipped at the edges
