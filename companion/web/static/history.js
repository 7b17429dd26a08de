// Past flights: GET /api/flights (newest first) with their summaries and the report's plots.
"use strict";

(() => {
  const RESULT_WORDS = { completed: "Delivered and back", aborted: "Stopped", refused: "Did not fly" };
  const PLOT_WORDS = {
    "path_top.png": "Path seen from above", "path_3d.png": "Path in 3D", "velocity.png": "Speed",
    "attitude.png": "Attitude", "tracking_error.png": "Distance from the plan", "battery.png": "Battery",
  };

  function fact(dl, term, value) {
    if (value === null || value === undefined || value === "") return;
    const dt = document.createElement("dt");
    dt.textContent = term;
    const dd = document.createElement("dd");
    dd.textContent = value;
    dl.append(dt, dd);
  }

  function number(v, digits, unit) {
    return typeof v === "number" ? `${v.toFixed(digits)} ${unit}` : null;
  }

  async function draw(name, button) {
    button.disabled = true;
    button.textContent = "Drawing the plots…";
    const resp = await fetch(`/api/flights/${encodeURIComponent(name)}/plots`, {
      method: "POST", credentials: "same-origin",
    });
    if (!resp.ok) {
      const reply = await resp.json().catch(() => ({ error: `error ${resp.status}` }));
      button.textContent = `Not now: ${reply.error}`;
      button.disabled = false;
      return;
    }
    setTimeout(load, 2000);
  }

  function card(f, drawing) {
    const li = document.createElement("li");
    li.dataset.flight = f.name;
    const s = f.summary;
    const h = document.createElement("h2");
    const place = s.place ? `To the ${String(s.place).replace(/_/g, " ")}` : "Flight";
    h.textContent = `${place} – ${f.started}`;
    const result = document.createElement("p");
    result.className = `result ${s.result || "unknown"}`;
    result.textContent = s.result ? `${RESULT_WORDS[s.result] || s.result}${s.exit_reason && s.result !== "completed" ? `: ${s.exit_reason}` : ""}` : "In progress";
    const dl = document.createElement("dl");
    dl.className = "facts-list";
    fact(dl, "Time in the air", number(s.duration_s, 0, "s"));
    fact(dl, "Distance flown", number(s.flown_length_m, 1, "m"));
    fact(dl, "Energy", typeof s.energy_j === "number" ? `${(s.energy_j / 3600).toFixed(2)} Wh` : null);
    fact(dl, "Battery at the end", number(s.battery_pct_end, 0, "%"));
    if (s.failsafes && s.failsafes.length) fact(dl, "Safety stops", s.failsafes.join(", ").replace(/_/g, " "));
    li.append(h, result, dl);
    if (f.plots.length) {
      const plots = document.createElement("div");
      plots.className = "plots";
      for (const p of f.plots) {
        const img = document.createElement("img");
        img.alt = PLOT_WORDS[p] || p;
        img.src = `/api/flights/${encodeURIComponent(f.name)}/plots/${encodeURIComponent(p)}`;
        plots.appendChild(img);
      }
      li.appendChild(plots);
    } else if (s.result) {
      const b = document.createElement("button");
      b.type = "button";
      b.className = "secondary draw";
      b.textContent = drawing ? "Drawing the plots…" : "Draw the plots";
      b.disabled = drawing;
      b.addEventListener("click", () => draw(f.name, b));
      li.appendChild(b);
    }
    return li;
  }

  async function load() {
    const resp = await fetch("/api/flights", { credentials: "same-origin" });
    const data = await resp.json();
    const list = document.getElementById("flights");
    const drawing = new Set(data.drawing);
    list.replaceChildren(...data.flights.map((f) => card(f, drawing.has(f.name))));
    document.getElementById("empty").hidden = data.flights.length > 0;
    if (drawing.size) setTimeout(load, 2000);
  }

  load();
})();
