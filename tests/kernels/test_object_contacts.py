"""kernels/object_contacts.py: which robot parts touch the object, and the highest contact point."""

import numpy as np
import pytest
import warp as wp

from kernels.object_contacts import HEIGHT, NORMAL_Z, PARTS, ObjectContactParts, part_of


def test_parts_are_named_from_the_geom_names():
    assert [part_of(n) for n in ("L1_foot", "L6_tibia", "R2_femur", "chassis", "bumper", None)] == [
        0,
        1,
        2,
        3,
        4,
        4,
    ]
    assert PARTS[part_of("L1_foot")] == "foot"


class _Contacts:  # the fields of mujoco_warp's contact list that the kernel reads
    def __init__(self, geom, worldid, dist, ctype, pos, normal):
        self.geom = wp.array(np.array(geom, np.int32), dtype=wp.vec2i)
        self.worldid = wp.array(np.array(worldid, np.int32), dtype=int)
        self.dist = wp.array(np.array(dist, np.float32), dtype=float)
        self.type = wp.array(np.array(ctype, np.int32), dtype=int)
        self.pos = wp.array(np.array(pos, np.float32), dtype=wp.vec3)
        frame = np.tile(np.eye(3, dtype=np.float32), (len(normal), 1, 1))
        frame[:, 0] = np.array(normal, np.float32)  # the normal is the frame's first row
        self.frame = wp.array(frame, dtype=wp.mat33)


class _Data:
    def __init__(self, nacon, contact):
        self.nacon = wp.array([nacon], dtype=int)
        self.contact = contact


def test_flags_and_height_per_world():
    # geoms: 0 floor, 1 chassis, 2 L1_tibia, 3 L1_foot, 4 object
    names = ["floor", "chassis", "L1_tibia", "L1_foot", "object_box"]
    parts = ObjectContactParts(3, names, robot=[1, 2, 3], object_geomid=[4])
    c = _Contacts(
        geom=[(3, 4), (4, 2), (0, 4), (1, 4), (3, 4), (1, 4)],
        worldid=[0, 1, 0, 2, 2, 2],
        dist=[-0.001, -0.002, -0.003, 0.004, -0.001, -0.001],
        ctype=[1, 1, 1, 1, 0, 1],
        pos=[(0, 0, 0.12), (0, 0, 0.31), (0, 0, 0.0), (0, 0, 0.2), (0, 0, 0.1), (0, 0, 0.25)],
        normal=[(1, 0, 0), (0.6, 0, -0.8), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)],
    )
    parts.compute(_Data(5, c))  # the 6th entry is stale (beyond nacon)
    out = parts.out.numpy()
    foot, tibia, chassis = (PARTS.index(p) for p in ("foot", "tibia", "chassis"))
    expect = np.zeros((3, len(PARTS) + 2), np.float32)
    expect[0, foot], expect[0, HEIGHT] = 1.0, 0.12  # the floor-object contact is not the robot's
    expect[1, tibia], expect[1, HEIGHT], expect[1, NORMAL_Z] = 1.0, 0.31, 0.8  # either order; |n_z|
    # world 2: inside a margin (dist > 0), not a constraint, or stale: nothing
    np.testing.assert_allclose(out, expect, atol=1e-6)
    assert out[:, chassis].sum() == 0
    parts.compute(_Data(0, c))  # each step starts from zero
    assert not parts.out.numpy().any()


def test_a_geom_cannot_be_robot_and_object():
    with pytest.raises(ValueError, match="both robot and object"):
        ObjectContactParts(1, ["a", "b"], robot=[0, 1], object_geomid=[1])
