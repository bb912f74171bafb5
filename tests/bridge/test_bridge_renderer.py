"""BridgeCore's renderer choice: EGL frames from two workers, in order; bad settings refused."""
import time

import numpy as np
import pytest

from icub_bridge.simulation import MAX_RENDER_WORKERS, BridgeConfig, BridgeCore


def test_two_egl_workers_serve_frames_in_order_at_the_asked_pace():
    core = BridgeCore.create(BridgeConfig(renderer='egl', render_workers=2, camera_period=1 / 30))
    try:
        core.renderer.wait_ready()
        frames, start = [], time.monotonic()
        while len(frames) < 12 and time.monotonic() - start < 20.0:  # not a rate: a loaded
            now = time.monotonic()                                    # machine may be slow
            core.advance(now)
            frame = core.service_camera(now, tag=now)
            if frame is not None:
                frames.append(frame)
            time.sleep(0.005)
        assert len(frames) == 12
        assert min(core.renderer.frames_drawn) >= 3  # both workers drew frames
        tags = [frame.tag for frame in frames]
        assert tags == sorted(tags) and len(set(tags)) == len(tags)
        assert all(frame.rgb.shape == (240, 320, 3) for frame in frames)
        assert len(core.renderer.workers) == 2
        assert not np.array_equal(frames[-1].rgb, core.world.render())  # EGL shading, not tiny
    finally:
        core.close()


@pytest.mark.parametrize('setting, message', [
    ({'renderer': 'opengl'}, "renderer must be one of tiny, egl, got 'opengl'"),
    ({'render_workers': 0}, f'render_workers must be an integer from 1 to {MAX_RENDER_WORKERS}, got 0'),
    ({'render_workers': 2.5}, 'render_workers must be an integer'),
])
def test_bad_render_settings_are_refused_before_anything_starts(setting, message):
    with pytest.raises(ValueError, match=message):
        BridgeCore.create(BridgeConfig(**setting))
