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


def test_extend_to_feet_continues_columns_down_through_ground_only():
    from casnav.objects.mask import extend_to_feet
    from casnav.objects.params import ObjectParams

    # an upright object at 5 m (rows 20..89, cols 40..59) standing on ground pixels from row 90
    depth = np.full((120, 100), 20.0, np.float32)
    depth[20:96, 40:60] = 5.0                 # its bottom rows 90..95 lie within the ground tolerance
    depth[96:, :] = 5.05                      # the ground it stands on, then farther away below
    depth[96:, 40:60] = np.linspace(5.05, 4.0, 24, dtype=np.float32)[:, None]
    ground = np.zeros(depth.shape, bool)
    ground[90:, :] = True
    labels = np.zeros(depth.shape, np.uint16)
    labels[20:90, 40:60] = 3                  # the mask, stopped above the ground pixels
    labels[90:120, 55:60] = 7                 # another object's pixels are never taken
    window = (30, 10, 70, 120)
    added = extend_to_feet(depth, ground, labels, 3, window, 10, ObjectParams())
    assert added == (15 * 10)
    assert (labels[90:100, 40:55] == 3).all()          # the feet and, within 10 rows, the contact
    assert (labels[100:, 40:55] == 0).all()            # no further than rows_px
    assert (labels[90:120, 55:60] == 7).all()
    assert (labels[:, :40] == 0).all() and (labels[:, 60:] == 0).all()
    # a depth step larger than the mask's tolerance stops a column
    labels[90:100, 40:55] = 0
    depth[93, 40:45] = 9.0
    extend_to_feet(depth, ground, labels, 3, window, 10, ObjectParams())
    assert (labels[90:93, 40:45] == 3).all() and (labels[93:, 40:45] == 0).all()
    assert extend_to_feet(depth, ground, labels, 4, window, 10, ObjectParams()) == 0   # no such mask
