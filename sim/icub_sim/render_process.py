"""Camera frames drawn in a process of their own, so physics keeps real time while one renders.

A TinyRenderer frame takes 35-110 ms here and physics needs about 0.12 s of CPU per simulated
second: one thread cannot keep both plus a 50 Hz joint stream. The physics process sends a
World.snapshot() down a pipe; the worker (started with the 'spawn' context, so it shares no
PyBullet state with its parent) applies it to a render-only replica of the world and sends
the RGB bytes back. One request is in flight at a time; the caller polls for the answer.

The worker ends when the pipe closes (its parent exited or died) or on an explicit stop, and
ignores SIGINT: a Ctrl-C in a terminal reaches the whole process group, and the parent, not
the worker, decides when rendering stops.

RenderPool runs several workers that draw alternate frames (on two cores a second worker
nearly doubles the frame rate a slow renderer can keep), and hands the frames back in the
order they were asked for. The workers run at a lower priority than their parent, so the
physics and joint-state process gets a core first whenever it wants one.
"""
from __future__ import annotations

import collections
import multiprocessing
import os
import signal
from dataclasses import dataclass

import numpy as np

from .camera import CameraIntrinsics
from .robot import DEFAULT_MODEL

STOP = 'stop'
READY = 'ready'
FAILED = 'failed'  # (FAILED, reason): the worker could not start
# Render workers yield the CPU to the bridge (niceness 0): joint states first, frames second.
RENDER_NICENESS = 5
# Below the waist the legs are hidden by the table and the robot's own body from every
# neck pose with neck_pitch >= 0 (checked pixel by pixel over the neck's range); skipping
# their meshes there cuts a frame from ~57 ms to ~35 ms. Looking further down, they are drawn.
LEG_LINK_MARKERS = ('hip', 'leg', 'ankle')
LEGS_CULLED_FROM_NECK_PITCH = 0.0
# The eye sits inside the head: these links never show in its image (checked over random
# arm and neck poses), yet the head is the most detailed mesh of all.
NEVER_SEEN_LINKS = ('head', 'neck_2')
# A link whose bounding box, grown by this much, lies wholly outside the view is not drawn.
# The box is PyBullet's (of the collision shapes); the margin covers visual meshes that
# stick out of them.
VIEW_MARGIN_M = 0.03
INVISIBLE = (1.0, 1.0, 1.0, 0.0)
VISUAL_LINK, VISUAL_RGBA = 1, 7  # getVisualShapeData tuple indices


class RenderError(RuntimeError):
    """The render worker died, did not start, or answered with something other than a frame."""


@dataclass(frozen=True)
class RenderSettings:
    model: str = DEFAULT_MODEL
    lexicon_path: str | None = None
    cull_hidden: bool = True
    renderer: str = 'tiny'          # camera.RENDERERS: 'tiny' or 'egl'
    niceness: int = RENDER_NICENESS  # added to the parent's


def outside_view(corners: np.ndarray, eye, gaze, up, intrinsics: CameraIntrinsics) -> bool:
    """True if all the points lie beyond one plane of the camera's view frustum."""
    z = gaze / np.linalg.norm(gaze)
    y = -up / np.linalg.norm(up)  # image rows grow downwards
    x = np.cross(y, z)
    p = (corners - eye) @ np.stack([x, y, z]).T  # camera coordinates, one row per point
    k = intrinsics
    inside = (  # each column: the point is on the visible side of one plane
        p[:, 2] > k.near,
        k.fx * p[:, 0] + k.cx * p[:, 2] >= 0,                 # u >= 0
        k.fx * p[:, 0] + (k.cx - k.width) * p[:, 2] <= 0,     # u <= width
        k.fy * p[:, 1] + k.cy * p[:, 2] >= 0,                 # v >= 0
        k.fy * p[:, 1] + (k.cy - k.height) * p[:, 2] <= 0)    # v <= height
    return any(not plane.any() for plane in inside)


class MeshCulling:
    """Hides the robot meshes a render replica cannot see, so the TinyRenderer skips them.

    Three rules, each exact for the image: the head links around the eye always, the legs
    while neck_pitch >= 0 (occluded), and any link whose grown bounding box is outside the
    view frustum.
    """

    def __init__(self, world):
        self.world = world
        self.client = world.client
        self.body = world.robot.body_id
        self.legs = {index for name, index in world.robot.links.items()
                     if any(marker in name for marker in LEG_LINK_MARKERS)}
        # A link may have several meshes, each with its own colour: link -> [(shape, rgba)].
        self.colours: dict[int, list] = {}
        for shape in self.client.getVisualShapeData(self.body):
            meshes = self.colours.setdefault(shape[VISUAL_LINK], [])
            meshes.append((len(meshes), shape[VISUAL_RGBA]))
        self.never_seen = {world.robot.links[name] for name in NEVER_SEEN_LINKS}
        self.hidden: set[int] = set()

    def invisible_links(self, neck_pitch: float) -> set[int]:
        from .robot import HEAD_LINK
        camera = self.world.camera
        eye, gaze, up = camera.pose(*self.world.robot.link_pose(HEAD_LINK))
        hidden = set(self.never_seen)
        if neck_pitch >= LEGS_CULLED_FROM_NECK_PITCH:
            hidden |= self.legs
        for link in self.colours:
            if link in hidden:
                continue
            low, high = (np.array(v) for v in self.client.getAABB(self.body, link))
            low, high = low - VIEW_MARGIN_M, high + VIEW_MARGIN_M
            corners = np.array([[a, b, c] for a in (low[0], high[0]) for b in (low[1], high[1])
                                for c in (low[2], high[2])])
            if outside_view(corners, eye, gaze, up, camera.intrinsics):
                hidden.add(link)
        return hidden

    def update(self, neck_pitch: float) -> None:
        hide = self.invisible_links(neck_pitch)
        for link in hide - self.hidden:
            # Link-wide: the TinyRenderer skips a transparent link's meshes only this way.
            self.client.changeVisualShape(self.body, link, rgbaColor=INVISIBLE)
        for link in self.hidden - hide:
            for shape, rgba in self.colours[link]:
                self.client.changeVisualShape(self.body, link, shapeIndex=shape, rgbaColor=rgba)
        self.hidden = hide


def serve(connection, settings: RenderSettings) -> None:
    """The worker's main loop: snapshot in, frame bytes out, until STOP or the pipe closes."""
    # The parent stops it (STOP, or the pipe closing): a terminal's Ctrl-C or SIGTERM to the
    # whole process group must not kill it under the parent's feet.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
        # Spawned by a bridge on real-time priority (icub_ros.realtime): frames are not the
        # control path, so the worker goes back to ordinary scheduling before its niceness.
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if settings.niceness:
        os.nice(settings.niceness)
    from .egl import RendererUnavailable
    from .lexicon import load_lexicon
    from .world import World
    try:
        world = World.create(load_lexicon(settings.lexicon_path), settings.model, physics=False,
                             renderer=settings.renderer)
    except (RendererUnavailable, ValueError, OSError) as err:
        connection.send((FAILED, f'{type(err).__name__}: {err}'))
        return
    culling = MeshCulling(world) if settings.cull_hidden else None
    try:
        connection.send(READY)  # inside: a parent stopped during our start is a clean end too
        while True:
            try:
                snapshot = connection.recv()
            except EOFError:
                return
            if snapshot == STOP:
                return
            world.apply_snapshot(snapshot)
            if culling is not None:
                culling.update(snapshot.joint_positions.get('neck_pitch', 0.0))
            connection.send_bytes(world.render().tobytes())
    except (BrokenPipeError, ConnectionResetError):
        return
    finally:
        world.close()


class RenderProcess:
    """The parent's handle on a render worker: request(snapshot), then poll() and receive()."""

    def __init__(self, settings: RenderSettings | None = None,
                 intrinsics: CameraIntrinsics | None = None):
        self.settings = settings or RenderSettings()
        self.intrinsics = intrinsics or CameraIntrinsics()
        self._connection = None
        self._process = None
        self._ready = False
        self.in_flight = False

    def start(self) -> 'RenderProcess':
        """Spawn the worker; returns at once (wait_ready() blocks until it can draw)."""
        context = multiprocessing.get_context('spawn')
        parent_end, child_end = context.Pipe(duplex=True)
        self._process = context.Process(target=serve, args=(child_end, self.settings),
                                        name='icub_render', daemon=True)
        self._process.start()
        child_end.close()
        self._connection = parent_end
        self.in_flight = False
        self._ready = False
        return self

    def ready(self) -> bool:
        """True once the worker can draw (never blocks; raises RenderError if it failed)."""
        if not self._ready and self._connection.poll():
            self.wait_ready(0.0)
        return self._ready

    def wait_ready(self, timeout: float = 60.0) -> None:
        if self._ready:
            return
        if not self._connection.poll(timeout):
            if not self.alive():
                raise RenderError('render worker exited while starting')
            raise RenderError(f'render worker not ready after {timeout:.0f} s')
        try:
            message = self._connection.recv()
        except EOFError:
            raise RenderError('render worker exited while starting') from None
        if isinstance(message, tuple) and message[:1] == (FAILED,):
            raise RenderError(f'render worker ({self.settings.renderer}) could not start: {message[1]}')
        if message != READY:
            raise RenderError(f'render worker sent {message!r} instead of {READY!r}')
        self._ready = True

    def alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    def request(self, snapshot) -> None:
        """Ask for a frame of `snapshot`; at most one request is in flight."""
        if self.in_flight:
            raise RenderError('a frame is already being rendered')
        self.wait_ready()
        try:
            self._connection.send(snapshot)
        except (BrokenPipeError, ConnectionResetError, OSError) as err:
            raise RenderError(f'render worker is gone: {err}') from None
        self.in_flight = True

    def poll(self) -> bool:
        """True when the frame asked for is ready to receive (never blocks)."""
        if not self.in_flight:
            return False
        try:
            return self._connection.poll()
        except (OSError, EOFError) as err:
            raise RenderError(f'render worker is gone: {err}') from None

    def receive(self) -> np.ndarray:
        """The requested frame, HxWx3 uint8 RGB (blocks until it is there)."""
        if not self.in_flight:
            raise RenderError('no frame was requested')
        try:
            data = self._connection.recv_bytes()
        except (EOFError, OSError) as err:
            self.in_flight = False
            raise RenderError(f'render worker died while rendering: {err or "pipe closed"}') from None
        self.in_flight = False
        k = self.intrinsics
        if len(data) != k.width * k.height * 3:
            raise RenderError(f'render worker sent {len(data)} bytes, expected {k.width}x{k.height}x3')
        return np.frombuffer(data, dtype=np.uint8).reshape(k.height, k.width, 3)

    def render(self, snapshot, timeout: float = 10.0) -> np.ndarray:
        """Blocking convenience: request, wait, receive."""
        self.request(snapshot)
        if not self._connection.poll(timeout):
            raise RenderError(f'no frame after {timeout:.0f} s')
        return self.receive()

    def close(self, timeout: float = 5.0) -> None:
        if self._connection is not None:
            try:
                self._connection.send(STOP)
            except (BrokenPipeError, ConnectionResetError, OSError):
                pass
            self._connection.close()
            self._connection = None
        if self._process is not None:
            self._process.join(timeout)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout)
            self._process = None

    def __enter__(self) -> 'RenderProcess':
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


class RenderPool:
    """Several render workers drawing alternate frames, handed back in the order asked for.

    request(snapshot, tag) goes to an idle worker (can_request() says whether there is one);
    poll() is True when the oldest frame asked for is done, receive() returns it with its
    tag. A later frame that finishes first waits for it, so frames never go out of order.
    """

    def __init__(self, settings: RenderSettings | None = None,
                 intrinsics: CameraIntrinsics | None = None, workers: int = 1):
        if workers < 1:
            raise ValueError(f'render workers must be at least 1, got {workers}')
        self.settings = settings or RenderSettings()
        self.intrinsics = intrinsics or CameraIntrinsics()
        self.workers = [RenderProcess(self.settings, self.intrinsics) for _ in range(workers)]
        self.frames_drawn = [0] * workers  # per worker, frames received from it
        self._turn = 0  # the worker asked first next time
        self._queue: collections.deque = collections.deque()  # (worker, tag), oldest first

    def start(self) -> 'RenderPool':
        for worker in self.workers:
            worker.start()
        self._queue.clear()
        return self

    def wait_ready(self, timeout: float = 60.0) -> None:
        for worker in self.workers:
            worker.wait_ready(timeout)

    def ready(self) -> bool:
        """True once every worker can draw (never blocks; RenderError if one failed)."""
        return all([worker.ready() for worker in self.workers])

    def alive(self) -> bool:
        return all(worker.alive() for worker in self.workers)

    @property
    def in_flight(self) -> int:
        return len(self._queue)

    def can_request(self) -> bool:
        """An idle worker that is ready to draw exists (never blocks)."""
        return any(not worker.in_flight and worker.ready() for worker in self.workers)

    def request(self, snapshot, tag=None) -> None:
        # Round robin from the worker after the last one asked: workers take turns even when
        # one alone could keep up, so each stays warm and their load is shared.
        count = len(self.workers)
        order = [self.workers[(self._turn + k) % count] for k in range(count)]
        idle = [worker for worker in order if not worker.in_flight and worker.ready()]
        if not idle:
            raise RenderError('every render worker is busy')
        idle[0].request(snapshot)
        self._queue.append((idle[0], tag))
        self._turn = (self.workers.index(idle[0]) + 1) % count

    def poll(self) -> bool:
        return bool(self._queue) and self._queue[0][0].poll()

    def receive(self):
        """(frame, tag) of the oldest request (blocks until it is there)."""
        if not self._queue:
            raise RenderError('no frame was requested')
        worker, tag = self._queue.popleft()
        frame = worker.receive()
        self.frames_drawn[self.workers.index(worker)] += 1
        return frame, tag

    def render(self, snapshot, timeout: float = 10.0):
        """Blocking convenience for an idle pool: request, wait, receive the frame."""
        if self._queue:
            raise RenderError('render() needs an idle pool: frames are still in flight')
        self.request(snapshot)
        worker = self._queue[-1][0]
        if not worker._connection.poll(timeout):
            raise RenderError(f'no frame after {timeout:.0f} s')
        return self.receive()[0]

    def close(self, timeout: float = 5.0) -> None:
        for worker in self.workers:
            worker.close(timeout)
        self._queue.clear()

    def __enter__(self) -> 'RenderPool':
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
