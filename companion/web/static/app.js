// The household's page: buttons, the state line in words, battery, the drone on the top view, live over a
// WebSocket. Commands are POST /api/command with the control protocol's JSON; the cookie carries the token.
"use strict";

(() => {
  const AT_REST = new Set(["idle", "completed", "aborted", "failed"]);
  const $ = (id) => document.getElementById(id);
  let view = null;
  let lastState = null;
  let lastWords = null;
  let retryMs = 1000;
  let placesKey = null; // the place names the buttons were made for (a taught place changes them)
  let viewStale = false; // the map changed in flight: the top view is rebuilt once the drone is at rest

  function showReply(text, refused) {
    const r = $("reply");
    r.textContent = text;
    r.classList.toggle("refused", Boolean(refused));
  }

  async function send(cmd, okText) {
    try {
      const resp = await fetch("/api/command", {
        method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(cmd),
        credentials: "same-origin",
      });
      if (resp.status === 401) { showReply("Not allowed: open the page with the household link again.", true); return; }
      const reply = await resp.json();
      if (reply.ok) showReply(okText, false);
      else showReply(`Not now: ${reply.error}`, true);
    } catch (e) {
      showReply("The drone's computer does not answer.", true);
    }
  }

  function addStep(words) {
    const li = document.createElement("li");
    li.textContent = words;
    const steps = $("steps");
    steps.appendChild(li);
    while (steps.children.length > 40) steps.removeChild(steps.firstChild);
  }

  function onStatus(status, words) {
    if (words !== lastWords) {
      $("words").textContent = words;
      document.title = `${words} – Assistant drone`;
      lastWords = words;
      addStep(words);
    }
    const pct = status.vehicle.battery_pct;
    const battery = $("battery");
    battery.textContent = pct === null || pct === undefined ? "Battery –" : `Battery ${Math.round(pct)} %`;
    battery.classList.toggle("low", pct !== null && pct !== undefined && pct < 25);
    const link = $("link");
    link.textContent = status.link.connected ? "connected" : "offline";
    link.className = `link ${status.link.connected ? "on" : "off"}`;
    const resting = AT_REST.has(status.state);
    const key = (status.places || []).join("\n");
    if (placesKey !== null && key !== placesKey) loadMap(resting);
    else if (viewStale && resting) loadMap(true);
    placesKey = key;
    $("come-back").disabled = resting;
    $("land").disabled = resting;
    if (resting) $("confirm").hidden = true;
    if (status.state !== lastState) {
      if (AT_REST.has(lastState) && !resting && view) { view.clearTrack(); }
      lastState = status.state;
      refreshPlan();
    }
    if (view) {
      const att = status.vehicle.attitude_deg;
      view.setTarget(status.target);
      view.setDrone(status.vehicle.position_m, att ? att[2] : null, !resting);
    }
  }

  async function refreshPlan() {
    if (!view) return;
    try {
      const resp = await fetch("/api/plan", { credentials: "same-origin" });
      if (resp.ok) view.setPlan((await resp.json()).planned_path);
    } catch (e) { /* the next state change asks again */ }
  }

  function connect() {
    const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
    ws.onopen = () => { retryMs = 1000; };
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === "status") onStatus(msg.status, msg.words);
    };
    ws.onclose = (ev) => {
      $("link").textContent = "offline";
      $("link").className = "link off";
      if (ev.code === 4401) { showReply("The household link changed: open the new link.", true); return; }
      setTimeout(connect, retryMs);
      retryMs = Math.min(retryMs * 2, 10000);
    };
  }

  function placeButtons(places) {
    const box = $("places");
    box.replaceChildren();
    for (const p of places) {
      const b = document.createElement("button");
      b.type = "button";
      b.dataset.place = p.name;
      b.textContent = `Bring it to ${p.words}`;
      b.addEventListener("click", () => send({ cmd: "goto", place: p.name }, `On its way to ${p.words}`));
      box.appendChild(b);
    }
  }

  async function start() {
    $("come-back").addEventListener("click", () => send({ cmd: "abort" }, "Coming back to the dock"));
    $("land").addEventListener("click", () => { $("confirm").hidden = false; $("land-yes").focus(); });
    $("land-no").addEventListener("click", () => { $("confirm").hidden = true; });
    $("land-yes").addEventListener("click", () => { $("confirm").hidden = true; send({ cmd: "land" }, "Landing where it is"); });
    await loadMap(true);
    connect();
  }

  // The map's places as buttons and, with ``redraw`` (the drone at rest: no track to lose), the top view.
  async function loadMap(redraw) {
    try {
      const resp = await fetch("/api/map", { credentials: "same-origin" });
      const map = (await resp.json()).map;
      placeButtons(map.places);
      if (redraw || !view) {
        view = new TopView.View($("map"), map);
        viewStale = false;
        refreshPlan();
      } else {
        viewStale = true;
      }
    } catch (e) {
      showReply("Could not load the map of the home.", true);
    }
  }

  start();
})();
