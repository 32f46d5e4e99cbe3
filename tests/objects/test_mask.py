import numpy as np

from casnav.objects.mask import mask_box


def test_mask_box_ignores_a_thin_leak_at_the_feet():
    # a person 20 px wide, 80 px tall, whose mask leaked 3 rows high, 30 px sideways at the feet
    labels = np.zeros((120, 160), np.uint16)
    labels[20:100, 60:80] = 4
    labels[97:100, 80:110] = 4
    window = (0, 0, 160, 120)
    assert mask_box(labels, 4, window) == (60, 20, 110, 100)
    assert mask_box(labels, 4, window, 0.25) == (60, 20, 80, 100)
    # a head narrower than the shoulders (8 of 20 px) is kept
    labels[10:20, 66:74] = 4
    assert mask_box(labels, 4, window, 0.25) == (60, 10, 80, 100)
    assert mask_box(labels, 5, window, 0.25) is None
