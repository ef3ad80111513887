// Kinescope's live view. Everything arrives as server-sent events (/events); images
// are fetched when an event names them. No polling: the only timer plays frames.
"use strict";

const $ = (id) => document.getElementById(id);
const view = $("view"), errorBox = $("error"), empty = $("empty");
const slider = $("slider"), playBtn = $("play"), followBtn = $("follow");

const st = {
  generation: 0,
  started: null,      // the `started` event of the current render
  finished: new Set(),
  refining: null,     // frame being rendered
  lastPass: null,     // latest `pass` event
  shown: null,        // frame on screen
  follow: true,       // show the frame being refined
  playing: false,
  cache: new Map(),   // frame -> preloaded Image (current generation)
};

function setText(id, s) { $(id).textContent = s; }

let wanted = 0; // the latest image asked for: an older one that loads late is not shown
// Small renders are enlarged by a whole factor to fill the window; large ones shrink to
// fit its width.
function fitView() {
  const s = st.started;
  if (!s) return;
  const room = Math.min((window.innerWidth - 32) / s.width, (window.innerHeight - 150) / s.height);
  view.style.width = s.width * Math.max(1, Math.floor(room)) + "px";
}
window.addEventListener("resize", fitView);

function showImage(url, low, isFinal) {
  // Swap only once the new image is decoded: no flash of an empty frame.
  const ticket = ++wanted;
  const img = new Image();
  img.onload = () => {
    if (ticket !== wanted) return;
    view.src = img.src;
    view.hidden = false;
    view.classList.toggle("low", !!low);
    fitView();
    empty.hidden = true;
    view.dataset.url = url;
    view.dataset.final = String(!!isFinal);
  };
  img.src = url;
}

function frameUrl(f) { return "/frames/" + f + ".png?g=" + st.generation; }

function renderTicks() {
  const t = $("ticks");
  if (!st.started) { t.replaceChildren(); return; }
  const [a, b] = st.started.frames;
  if (b - a <= 1 || b - a > 2000) { t.replaceChildren(); return; }
  const ticks = [];
  for (let f = a; f < b; f++) {
    const i = document.createElement("i");
    i.title = "frame " + f;
    if (st.finished.has(f)) i.className = "done";
    if (f === st.refining) i.className = "refining";
    if (f === st.shown) i.classList.add("shown");
    i.onclick = () => { setFollow(false); showFrame(f); };
    ticks.push(i);
  }
  t.replaceChildren(...ticks);
}

function frameLabel() {
  if (st.shown === null) return "";
  let s = "frame " + st.shown;
  if (st.shown === st.refining) s += " (rendering)";
  else if (!st.finished.has(st.shown)) s += " (from an earlier render)";
  return s;
}

function showFrame(f) {
  st.shown = f;
  slider.value = f;
  if (f === st.refining && st.lastPass && st.lastPass.frame === f) {
    showImage(st.lastPass.image, st.lastPass.pass === 0, st.lastPass.final);
  } else {
    showImage(frameUrl(f), false, st.finished.has(f));
  }
  setText("frame-label", frameLabel());
  renderTicks();
}

function setFollow(on) {
  st.follow = on;
  followBtn.setAttribute("aria-pressed", String(on));
  if (on && st.refining !== null) showFrame(st.refining);
}

function setupFrames() {
  const s = st.started;
  const many = s && s.frames[1] - s.frames[0] > 1;
  $("frames").hidden = !many;
  if (!s) return;
  slider.min = s.frames[0];
  slider.max = s.frames[1] - 1;
  if (st.shown === null || st.shown < s.frames[0] || st.shown >= s.frames[1]) st.shown = s.frames[0];
  slider.value = st.shown;
  setText("s-size", s.width + "×" + s.height);
  renderTicks();
}

function status(p) {
  setText("s-frame", "frame " + p.frame);
  setText("s-size", p.width + "×" + p.height + (p.pass === 0 ? " preview" : ""));
  const target = st.started ? st.started.spp : p.spp;
  setText("s-spp", p.spp + " / " + target + " spp");
  setText("s-time", (p.since_save_ms / 1000).toFixed(3) + " s since save");
  setText("s-rate", p.mrays_per_s.toFixed(1) + " Mrays/s");
}

function progress(done, total) {
  $("bar").firstElementChild.style.width = total ? (100 * done / total).toFixed(1) + "%" : "0";
}

function showError(message) {
  errorBox.textContent = message;
  errorBox.hidden = !message;
}

function onStarted(s) {
  st.generation = s.generation;
  st.started = s;
  st.finished = new Set();
  st.cache = new Map();
  st.refining = s.frames[0];
  // Not when this scene waited for the render before it while a newer save failed.
  if (s.clears_error) showError(null);
  setupFrames();
}

function onPass(p) {
  if (p.generation < st.generation) return;
  st.lastPass = p;
  st.refining = p.frame;
  status(p);
  progress(1, 1);
  if (st.follow) {
    st.shown = p.frame;
    slider.value = p.frame;
  }
  if (st.shown === p.frame) showImage(p.image, p.pass === 0, p.final);
  setText("frame-label", frameLabel());
  renderTicks();
}

function onFrame(e) {
  if (e.generation < st.generation) return;
  st.finished.add(e.frame);
  const img = new Image();
  img.src = e.image;
  st.cache.set(e.frame, img);
  renderTicks();
  setText("frame-label", frameLabel());
}

const handlers = {
  hello(h) {
    setText("scene", h.scene);
    document.title = h.scene + " — Kinescope live";
    st.generation = h.generation;
    st.started = h.started;
    st.finished = new Set(h.finished);
    st.refining = h.refining;
    setupFrames();
    if (h.pass) onPass(h.pass);
    if (h.done) handlers.finished(h.done);
    showError(h.error);
  },
  started: onStarted,
  pass: onPass,
  frame: onFrame,
  progress(p) { if (p.generation >= st.generation) progress(p.done, p.tiles); },
  finished(f) {
    if (f.generation !== st.generation) return;
    st.refining = null;
    progress(0, 0);
    setText("s-time", (f.since_save_ms / 1000).toFixed(3) + " s since save (done)");
    setText("frame-label", frameLabel());
    renderTicks();
  },
  cancelled(c) { if (c.generation === st.generation) progress(0, 0); },
  // Not `error`: that name is EventSource's own, for a lost connection.
  failed(e) { showError(e.message); },
};

function connect() {
  const es = new EventSource("/events");
  es.onopen = () => { $("conn").textContent = "live"; $("conn").className = ""; };
  es.onerror = () => {
    $("conn").textContent = "reconnecting…";
    $("conn").className = "down";
    // The browser retries a dropped stream by itself, but gives up on a refusal (too
    // many pages open, a restarting server): then try again in a while.
    if (es.readyState === EventSource.CLOSED) setTimeout(connect, 2000);
  };
  for (const [name, fn] of Object.entries(handlers)) {
    es.addEventListener(name, (ev) => fn(JSON.parse(ev.data)));
  }
}

slider.addEventListener("input", () => { setFollow(false); showFrame(Number(slider.value)); });
followBtn.addEventListener("click", () => setFollow(!st.follow));

// Play: steps through the finished frames at the scene's fps.
let playTimer = null;
function stepPlay() {
  const s = st.started;
  if (!s) return;
  const done = [...st.finished].sort((a, b) => a - b);
  if (!done.length) return;
  const next = done.find((f) => f > st.shown);
  showFrame(next === undefined ? done[0] : next);
}
playBtn.addEventListener("click", () => {
  st.playing = !st.playing;
  playBtn.setAttribute("aria-pressed", String(st.playing));
  playBtn.textContent = st.playing ? "pause" : "play";
  clearInterval(playTimer);
  if (st.playing) {
    setFollow(false);
    const fps = st.started && st.started.fps > 0 ? st.started.fps : 24;
    playTimer = setInterval(stepPlay, 1000 / fps);
  }
});

connect();
