"""The page's web server: aiohttp in its own thread and event loop, beside the ROS executor.

The node calls offer()/offer_row() from its callbacks; offer only schedules a hand-over to the
loop (call_soon_threadsafe), so no tab, slow or gone, can hold up a ROS callback, and
offer_row only appends to a queue that the loop hands over every ROWS_PERIOD_S. Each tab
has one sender task that takes its mailbox (hub.py) and writes it out; a tab whose socket
accepts nothing for `send_timeout` seconds is closed. Requests from a tab (protocol.py) are
answered in order with a reply that says what was published or why nothing was; a refused one
is also a line for `warn`.
"""
from __future__ import annotations

import asyncio
import json
import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable
from urllib.parse import urlsplit

from aiohttp import WSCloseCode, WSMsgType, web

from .hub import Hub
from .protocol import ClientMessageError, Request, parse_client_message

STATIC_DIR = Path(__file__).resolve().parent / 'static'
# Joint rows go to the tabs in batches this often, the rate the page redraws its plots: one
# message and one wake-up of the loop and of each tab per batch, not per row (20 a second).
ROWS_PERIOD_S = 0.2


class ServerStartError(RuntimeError):
    """The server could not listen (address in use, not an address of this machine, ...)."""


class RequestBudget:
    """At most `rate` requests a second per tab (a burst of `rate`): a stuck key or a script
    in a tab cannot flood the graph with commands."""

    def __init__(self, rate: float):
        self.rate, self.tokens, self.at = rate, rate, time.monotonic()

    def spend(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.rate, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


def json_text(value: dict) -> str:
    """A JSON text frame, compact."""
    return json.dumps(value, separators=(',', ':'))


class ViewerServer:
    def __init__(self, host: str, port: int, tools, on_request: Callable[[Request], None],
                 window_rows: int, hello: dict, log: Callable[[str], None] = print,
                 send_timeout: float = 5.0, requests_per_s: float = 5.0,
                 warn: Callable[[str], None] | None = None):
        self.host, self.port = host, int(port)
        self.tools = tuple(tools)
        self.on_request = on_request
        self.log = log
        self.warn = warn or log
        self.send_timeout = send_timeout
        self.requests_per_s = requests_per_s
        self.hub = Hub(window_rows)
        self._rows = deque(maxlen=window_rows)  # offered, not yet handed over (deque: thread-safe)
        self.hub.offer('hello', json.dumps({'type': 'hello', **hello}))
        self.url = ''
        self.loop: asyncio.AbstractEventLoop | None = None
        self._sockets: set[web.WebSocketResponse] = set()
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name='icub_viewer_http', daemon=True)

    # --- called from the node's thread ---------------------------------------------------
    def start(self, timeout: float = 10.0) -> str:
        """Listen; returns the page's URL. ServerStartError when it cannot."""
        self._thread.start()
        if not self._started.wait(timeout):
            raise ServerStartError(f'the web server did not start within {timeout:.0f} s')
        if self._start_error is not None:
            raise ServerStartError(f'cannot serve on {self.host}:{self.port}: {self._start_error}')
        return self.url

    @property
    def clients(self) -> int:
        return len(self.hub.boxes)

    def offer(self, kind: str, payload) -> None:
        """Hand the latest `kind` (str: a JSON text frame, bytes: a binary frame) to every tab."""
        self._call(self.hub.offer, kind, payload)

    def offer_json(self, kind: str, value: dict) -> None:
        self.offer(kind, json_text(value))

    def offer_together(self, *items) -> None:
        """Hand several (kind, payload) at once, a dict payload as JSON: each tab takes them in
        one batch, text frames before pictures (a picture and the overlay drawn over it)."""
        self._call(self._offer_all, [(kind, json_text(p) if isinstance(p, dict) else p) for kind, p in items])

    def offer_row(self, row) -> None:
        """Queue a joint row; the loop hands the queue to every tab every ROWS_PERIOD_S."""
        self._rows.append(row)

    def stop(self) -> None:
        if self.loop is not None and self._thread.is_alive():
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(10)

    def _call(self, fn, *args) -> None:
        if self.loop is not None and not self.loop.is_closed():
            try:
                self.loop.call_soon_threadsafe(fn, *args)
            except RuntimeError:  # the loop closed between the check and the call: shutting down
                pass

    # --- the server's own thread ---------------------------------------------------------
    def _offer_all(self, items) -> None:
        for kind, payload in items:
            self.hub.offer(kind, payload)

    def _hand_over_rows(self) -> None:
        rows = []
        while self._rows:
            rows.append(self._rows.popleft())
        if rows:
            self.hub.offer_rows(rows)

    def _rows_every_period(self) -> None:
        self._hand_over_rows()
        self.loop.call_later(ROWS_PERIOD_S, self._rows_every_period)

    def _run(self) -> None:
        self.loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self.loop)
        try:
            runner = self.loop.run_until_complete(self._listen())
        except (OSError, ValueError) as err:
            self._start_error = err
            self._started.set()
            self.loop.close()
            return
        self._started.set()
        self.loop.call_soon(self._rows_every_period)
        try:
            self.loop.run_forever()
        finally:
            self.loop.run_until_complete(self._shutdown(runner))
            self.loop.close()

    async def _listen(self) -> web.AppRunner:
        app = web.Application()
        app.router.add_get('/', self._index)
        app.router.add_get('/ws', self._websocket)
        app.router.add_static('/static/', STATIC_DIR)
        runner = web.AppRunner(app, handle_signals=False, access_log=None, shutdown_timeout=1.0)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        try:
            await site.start()
        except BaseException:
            await runner.cleanup()
            raise
        port = runner.addresses[0][1]
        host = f'[{self.host}]' if ':' in self.host else self.host
        self.url = f'http://{host}:{port}/'
        return runner

    async def _shutdown(self, runner: web.AppRunner) -> None:
        for ws in list(self._sockets):
            try:  # a stalled tab cannot take a close frame: it must not hold the shutdown
                await asyncio.wait_for(ws.close(code=WSCloseCode.GOING_AWAY, message=b'viewer stopping'), 1.0)
            except (asyncio.TimeoutError, ConnectionError, RuntimeError):
                pass
        await runner.cleanup()

    async def _index(self, _request) -> web.FileResponse:
        return web.FileResponse(STATIC_DIR / 'index.html', headers={'Cache-Control': 'no-cache'})

    async def _websocket(self, request: web.Request):
        # A WebSocket is not bound by the same-origin policy: without this check any web
        # site open in the user's browser could command the robot through the loopback port.
        origin = request.headers.get('Origin')
        if origin is not None and urlsplit(origin).netloc != request.host:
            return web.Response(status=403, text=f'origin {origin} may not use this viewer')
        ws = web.WebSocketResponse(heartbeat=15.0, max_msg_size=64 * 1024, compress=False)
        await ws.prepare(request)
        self._sockets.add(ws)
        self._hand_over_rows()  # a new tab's plot starts from the newest row
        box = self.hub.join()
        sender = asyncio.create_task(self._send(ws, box, request.transport))
        budget = RequestBudget(self.requests_per_s)
        self.log(f'tab connected from {request.remote} ({self.clients} open)')
        try:
            async for message in ws:
                if message.type in (WSMsgType.TEXT, WSMsgType.BINARY):
                    box.reply(self._answer(message.data, budget))
        finally:
            self.hub.leave(box)
            self._sockets.discard(ws)
            sender.cancel()
            self.log(f'tab closed ({self.clients} open; frames dropped for it: '
                     f'{sum(box.dropped.values())}, sent: {sum(box.sent.values())})')
        return ws

    def _answer(self, raw, budget: RequestBudget) -> str:
        try:
            request = parse_client_message(raw, self.tools)
            if not budget.spend():
                raise ClientMessageError(f'too many requests (at most {self.requests_per_s:g} a second)')
            self.on_request(request)
        except ClientMessageError as err:
            self.warn(f'refused a message from a tab: {err}')
            return json.dumps({'type': 'reply', 'ok': False, 'reason': str(err)})
        return json.dumps({'type': 'reply', 'ok': True, 'kind': request.kind, 'text': request.text})

    async def _send(self, ws: web.WebSocketResponse, box, transport) -> None:
        try:
            while not ws.closed:
                replies, latest, rows = await box.take()
                messages = list(replies)
                if rows:
                    messages.append(json_text({'type': 'joints', 'rows': rows}))
                # Words before pictures: a status is small and what the user waits for.
                messages += sorted(latest.values(), key=lambda m: isinstance(m, bytes))
                for message in messages:
                    send = ws.send_str(message) if isinstance(message, str) else ws.send_bytes(message)
                    await asyncio.wait_for(send, self.send_timeout)
                box.sent.update(latest.keys())
        except asyncio.TimeoutError:
            # A close frame cannot get through a socket that takes nothing either: cut it.
            self.log(f'closing a tab that took nothing for {self.send_timeout:g} s')
            if transport is not None:
                transport.abort()
        except (ConnectionError, RuntimeError):
            pass  # the tab went away while a message was on its way
