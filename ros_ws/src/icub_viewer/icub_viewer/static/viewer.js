// The viewer page: one WebSocket to the icub_viewer node; binary frames are JPEG pictures
// (first byte 0: camera, 1: segmentation), text frames are JSON objects with a "type".
'use strict';

const $ = id => document.getElementById(id);
const MEASURED = '#1f5fbf', COMMANDED = '#e07b00', EXECUTED = '#d11', TRAINED = '#000';

// What the browser test reads: frames drawn, and how many of them differed from the previous.
window.viewerStats = { cameraFrames: 0, distinctFrames: 0, cameraPaints: 0, frameTimes: [], messages: 0 };

const state = {
  socket: null,
  hello: null,
  rows: [],           // [t, 9 measured, 9 commanded]
  overlay: null,      // the next camera picture's: {known, points, width, height, target}
  jointCanvases: [],
  trajectoryCanvases: [],
  lastChecksum: -1,
  pending: [],        // the types of the requests sent and not answered yet, oldest first
};

// --- pictures: decode only the newest; a frame that arrives while one decodes replaces
// the waiting one, so a slow tab skips frames instead of falling behind.
const pictures = {
  0: { canvas: $('camera'), pending: null, busy: false, bitmap: null, camera: true },
  1: { canvas: $('segmented'), pending: null, busy: false, bitmap: null, camera: false },
};

function checksum(bytes) {
  let h = 2166136261;
  for (let i = 0; i < bytes.length; i += 3) { h = Math.imul(h ^ bytes[i], 16777619); }
  return (h ^ bytes.length) >>> 0;
}

function onPicture(buffer) {
  const bytes = new Uint8Array(buffer);
  const picture = pictures[bytes[0]];
  if (!picture) return;
  const jpeg = bytes.subarray(1);
  if (bytes[0] === 0) {
    const sum = checksum(jpeg);
    picture.pendingChanged = sum !== state.lastChecksum;
    state.lastChecksum = sum;
  }
  picture.pending = new Blob([jpeg], { type: 'image/jpeg' });
  // The node sends each picture right after its own frame's overlay: keep the two together.
  picture.pendingOverlay = picture.camera ? state.overlay : null;
  if (!picture.busy) decodeNext(picture);
}

function decodeNext(picture) {
  const blob = picture.pending;
  if (!blob) { picture.busy = false; return; }
  const changed = picture.pendingChanged, overlay = picture.pendingOverlay;
  picture.pending = null;
  picture.busy = true;
  createImageBitmap(blob).then(bitmap => {
    if (picture.bitmap) picture.bitmap.close();
    picture.bitmap = bitmap;
    picture.shownOverlay = overlay;
    drawPicture(picture);
    if (picture.camera) {
      const stats = window.viewerStats;
      stats.cameraFrames += 1;
      if (changed) stats.distinctFrames += 1;
      stats.frameTimes.push(performance.now());
      if (stats.frameTimes.length > 100) stats.frameTimes.shift();
    }
  }).catch(() => {}).finally(() => decodeNext(picture));
}

// Every change on the page costs the browser a frame (style, paint, composite), which on a
// 2-core machine is taken from the graph (docs/viewer.md). So a text is set only when it
// differs, and the camera is painted once per picture, with its own frame's overlay.
function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}

// A picture is drawn at most once per animation frame.
function drawPicture(picture) {
  if (picture.drawQueued) return;
  picture.drawQueued = true;
  requestAnimationFrame(() => { picture.drawQueued = false; paintPicture(picture); });
}

function paintPicture(picture) {
  const canvas = picture.canvas, ctx = canvas.getContext('2d');
  if (!picture.bitmap) return;
  if (picture.camera) window.viewerStats.cameraPaints += 1;
  ctx.drawImage(picture.bitmap, 0, 0, canvas.width, canvas.height);
  const overlay = picture.shownOverlay;
  if (!overlay || !overlay.known) return;  // the detector has not answered for this frame
  if (overlay.points.length > 2) {
    const sx = canvas.width / overlay.width, sy = canvas.height / overlay.height;
    ctx.strokeStyle = '#0f0';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    overlay.points.forEach(([x, y], i) => i ? ctx.lineTo(x * sx, y * sy) : ctx.moveTo(x * sx, y * sy));
    ctx.closePath();
    ctx.stroke();
  }
  if (overlay.target) {
    const { x, y } = overlay.target;
    ctx.strokeStyle = '#ff0';
    ctx.beginPath();
    ctx.moveTo(x - 6, y); ctx.lineTo(x + 6, y); ctx.moveTo(x, y - 6); ctx.lineTo(x, y + 6);
    ctx.stroke();
  }
}

// --- words -------------------------------------------------------------------------------
function quoted(command) { return command === '' ? '(empty command)' : `"${command}"`; }

const handlers = {
  hello(m) {
    state.hello = m;
    state.rows = [];  // a (re)connected tab gets the node's whole window next
    const picker = $('tool-picker');
    picker.replaceChildren(...[...m.tools, 'NONE'].map(name => new Option(name, name)));
    $('teach-tool').replaceChildren(...m.tools.map(name => new Option(name, name)));
    const names = [...m.arm_joints, ...m.head_joints];
    const plots = $('joint-plots');
    plots.replaceChildren();
    state.jointCanvases = names.map(name => ({ name, canvas: makeCanvas(plots, 230, 110) }));
    const trajectory = $('trajectory-plots');
    trajectory.replaceChildren();
    state.trajectoryCanvases = m.arm_joints.map(name => ({ name, canvas: makeCanvas(trajectory, 250, 110) }));
    $('connection').textContent = 'live';
    $('connection').className = 'on';
  },
  joints(m) {
    const last = state.rows.length ? state.rows[state.rows.length - 1][0] : -Infinity;
    if (m.rows.length && m.rows[0][0] < last) state.rows = [];  // the clock went back: a new plot
    state.rows.push(...m.rows);
    const window_s = state.hello ? state.hello.window_s : 10;
    const newest = state.rows.length ? state.rows[state.rows.length - 1][0] : 0;
    let drop = 0;
    while (drop < state.rows.length && state.rows[drop][0] < newest - window_s) drop++;
    if (drop) state.rows.splice(0, drop);
  },
  overlay(m) { state.overlay = m; },  // drawn with the picture that follows it
  rates(m) { state.rates = m; },
  detector(m) {
    setText($('seen'), m.status === 'tool' ? `sees: ${m.words}` : `${m.words}${m.reason ? ': ' + m.reason : ''}`);
  },
  status(m) {
    const log = m.log.filter(s => s.state !== 'ready');
    const list = $('status-log');
    list.replaceChildren(...log.slice(-14).reverse().map(s => {
      const li = document.createElement('li');
      li.className = s.state;
      li.textContent = `${new Date(s.stamp * 1000).toLocaleTimeString()} ${quoted(s.command)}: ${s.line}`;
      return li;
    }));
    const now = $('status-now');
    const last = m.log[m.log.length - 1];
    if (!last) return;
    now.className = 'headline ' + last.state;
    now.textContent = last.state === 'ready' ? 'ready: the robot is heard' : `${quoted(last.command)}: ${last.line}`;
  },
  trajectory(m) {
    const dtw = m.dtw_to_nearest === undefined ? '' : ` (DTW ${Number(m.dtw_to_nearest).toFixed(3)})`;
    $('trajectory-title').textContent =
      `${quoted(m.command)} \u2192 ${m.nearest_action}${dtw}: executed (red) against trained ${m.nearest_action} (black, dashed)`;
    state.trajectoryCanvases.forEach(({ name, canvas }, j) => {
      const series = [];
      if (m.trained) series.push({ xs: m.trained.map((_, i) => i), ys: m.trained.map(r => r[j]), color: TRAINED, dash: [4, 3] });
      series.push({ xs: m.executed.map((_, i) => i), ys: m.executed.map(r => r[j]), color: EXECUTED });
      drawPlot(canvas, series, { title: `${name} (step)` });
    });
  },
  // The node answers each request in order: a refusal does not say its kind, the queue does.
  reply(m) {
    const kind = state.pending.shift();
    showReply(m.kind ?? kind, m.ok, m.ok ? sentText(m) : `refused: ${m.reason}`);
  },
  lesson(m) {
    const now = $('lesson-now');
    now.className = `headline ${m.state}`;
    setText(now, m.line);
    const bar = $('lesson-progress');
    bar.hidden = !m.progress;
    if (m.progress) { bar.max = m.progress.max; bar.value = m.progress.value; }
    const unit = m.state === 'demonstrating' ? 'steps' : 'epochs';
    setText($('lesson-count'), m.progress ? `${m.progress.value} of ${m.progress.max} ${unit}` : '');
  },
};

function sentText(m) {
  switch (m.kind) {
    case 'tool': return `placed ${m.text}`;
    case 'teach': { const r = JSON.parse(m.text); return `asked to teach ${r.word} with the ${r.tool}`; }
    case 'undo': return 'asked to undo the last lesson';
    default: return `said ${quoted(m.text)}`;
  }
}

// A teach or undo request's answer goes under the teach form, the others' under the command box.
function showReply(kind, ok, text) {
  const line = kind === 'teach' || kind === 'undo' ? $('teach-reply') : $('reply');
  line.className = ok ? 'small' : 'small error';
  line.textContent = text;
}

// --- the teach form: what the page can check it checks, so a typo is one line, not a request.
function parseNumber(text) {
  const trimmed = text.trim();
  return trimmed === '' ? NaN : Number(trimmed);  // Number('') is 0: an empty box is no target
}

function teachMessage() {
  const word = $('teach-word').value.trim();
  if (!word) return { error: 'name the new word' };
  const target = ['teach-x', 'teach-y', 'teach-z'].map(id => parseNumber($(id).value));
  const bad = target.findIndex(v => !Number.isFinite(v));
  if (bad >= 0) return { error: `target ${'xyz'[bad]} must be a number (metres)` };
  const message = { type: 'teach', word, tool: $('teach-tool').value, target, iterative: $('teach-iterative').checked };
  const abstract = $('teach-abstract').value.trim();
  if (abstract) message.abstract = abstract;
  return { message };
}

function drawJoints() {
  if (!state.hello || !state.rows.length) return;
  const rows = state.rows, n = state.jointCanvases.length;
  const newest = rows[rows.length - 1][0];
  const xs = rows.map(r => r[0] - newest);
  state.jointCanvases.forEach(({ name, canvas }, j) => {
    drawPlot(canvas, [
      { xs, ys: rows.map(r => r[1 + n + j]), color: COMMANDED, dash: [5, 3] },
      { xs, ys: rows.map(r => r[1 + j]), color: MEASURED },
    ], { title: name, xmin: -state.hello.window_s, xmax: 0 });
  });
}

function drawRates() {
  const times = window.viewerStats.frameTimes.filter(t => t > performance.now() - 2000);
  const heard = state.rates ? `; the viewer hears camera ${state.rates.camera_hz ?? 0}/s, ` +
    `segmentation ${state.rates.segmented_hz ?? 0}/s, joint states ${state.rates.joint_states_hz ?? 0}/s` : '';
  setText($('rates'), `camera: ${(times.length / 2).toFixed(1)} frames/s drawn${heard}`);
}

// --- the socket ----------------------------------------------------------------------------
function send(message) {
  if (state.socket && state.socket.readyState === WebSocket.OPEN) {
    state.pending.push(message.type);
    state.socket.send(JSON.stringify(message));
  } else {
    showReply(message.type, false, 'refused: not connected to the viewer');
  }
}

function connect() {
  const socket = new WebSocket(`ws://${location.host}/ws`);
  socket.binaryType = 'arraybuffer';
  state.socket = socket;
  state.pending = [];  // the old socket's requests are answered on it or not at all
  // 'live' only once the node's hello is in (handlers.hello): before it the tool picker and the
  // plots are still empty.
  socket.onopen = () => { $('connection').textContent = 'connected; waiting for the node'; };
  socket.onclose = () => {
    $('connection').textContent = 'disconnected; retrying';
    $('connection').className = 'off';
    setTimeout(connect, 1000);
  };
  socket.onmessage = event => {
    window.viewerStats.messages += 1;
    if (event.data instanceof ArrayBuffer) { onPicture(event.data); return; }
    const message = JSON.parse(event.data);
    const handler = handlers[message.type];
    if (handler) handler(message);
  };
}

$('command-form').addEventListener('submit', event => {
  event.preventDefault();
  send({ type: 'command', text: $('command-box').value });
});
$('tool-form').addEventListener('submit', event => {
  event.preventDefault();
  send({ type: 'tool', tool: $('tool-picker').value });
});
$('teach-form').addEventListener('submit', event => {
  event.preventDefault();
  const { message, error } = teachMessage();
  if (error) showReply('teach', false, `not sent: ${error}`); else send(message);
});
$('teach-undo').addEventListener('click', () => send({ type: 'undo' }));
setInterval(drawJoints, 200);
setInterval(drawRates, 500);
connect();
