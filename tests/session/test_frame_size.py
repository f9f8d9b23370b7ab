import cv2
import numpy as np

from scara_view.session import Session


def test_a_frame_of_another_size_is_skipped_with_a_reason(hand_session):
    s = Session(hand_session)
    w, h = s.image_size
    name = s.files[2]
    cv2.imwrite(str(s.frames_dir / name), np.zeros((h // 2, w // 2, 3), np.uint8))
    frames = list(Session(hand_session).frames())
    assert [f.index for f in frames] == list(range(len(s)))  # nothing dropped or renumbered
    bad = frames[2]
    assert bad.image is None and f"{w // 2}x{h // 2}" in bad.error and f"{w}x{h}" in bad.error
    assert all(f.image is not None for i, f in enumerate(frames) if i != 2)
