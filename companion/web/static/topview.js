// The top view of the home as SVG, drawn from the map JSON of GET /api/map (room metres, ENU: x east,
// y north). One SVG unit is a centimetre; the screen's y grows down, so y is flipped.
"use strict";

const TopView = (() => {
  const NS = "http://www.w3.org/2000/svg";
  const S = 100; // SVG units per metre

  function el(name, attrs, parent) {
    const e = document.createElementNS(NS, name);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (parent) parent.appendChild(e);
    return e;
  }

  function heightClass(o) {
    if (o.top_m < 0.9) return "low";
    if (o.top_m < 1.8) return "mid";
    return "tall";
  }

  class View {
    constructor(svg, map) {
      this.svg = svg;
      this.map = map;
      this.h = map.size_m[1];
      svg.replaceChildren();
      svg.setAttribute("viewBox", `-20 -20 ${map.size_m[0] * S + 40} ${map.size_m[1] * S + 40}`);
      el("rect", { class: "room", x: 0, y: 0, width: map.size_m[0] * S, height: map.size_m[1] * S }, svg);
      for (const o of map.obstacles) {
        const [cx, cy] = this.xy(o.center_xy_m);
        if (o.shape === "box") {
          const [w, d] = [o.size_xy_m[0] * S, o.size_xy_m[1] * S];
          el("rect", { class: heightClass(o), x: cx - w / 2, y: cy - d / 2, width: w, height: d,
                       transform: `rotate(${-o.yaw_deg} ${cx} ${cy})` }, svg);
        } else {
          el("circle", { class: heightClass(o), cx, cy, r: o.radius_m * S }, svg);
        }
      }
      this.plan = el("polyline", { class: "plan", points: "" }, svg);
      this.track = el("polyline", { class: "track", points: "" }, svg);
      const [dx, dy] = this.xy(map.dock);
      el("rect", { class: "dock", x: dx - 22, y: dy - 22, width: 44, height: 44, rx: 6 }, svg);
      this.places = {};
      for (const p of map.places) {
        const [px, py] = this.xy(p.position_m);
        this.places[p.name] = el("circle", { class: "place", cx: px, cy: py, r: 16, "data-place": p.name }, svg);
        const right = px > map.size_m[0] * S * 0.7; // keep labels near the east wall inside the room
        const label = el("text", { x: right ? px - 24 : px + 24, y: py + 13, "text-anchor": right ? "end" : "start" },
                         svg);
        label.textContent = p.name.replace(/_/g, " ");
      }
      this.heading = el("line", { class: "heading", x1: 0, y1: 0, x2: 0, y2: 0, visibility: "hidden" }, svg);
      this.drone = el("circle", { id: "drone", class: "drone", cx: dx, cy: dy, r: 20, visibility: "hidden" }, svg);
      this.points = [];
    }

    xy(p) { return [p[0] * S, (this.h - p[1]) * S]; }

    pointsText(path) { return path.map((p) => this.xy(p).map((v) => v.toFixed(0)).join(",")).join(" "); }

    setPlan(path) { this.plan.setAttribute("points", this.pointsText(path || [])); }

    clearTrack() { this.points = []; this.track.setAttribute("points", ""); }

    setTarget(name) {
      for (const [n, c] of Object.entries(this.places)) c.classList.toggle("target", n === name);
    }

    setDrone(position, yawDeg, flying) {
      if (!position) {
        this.drone.setAttribute("visibility", "hidden");
        this.heading.setAttribute("visibility", "hidden");
        return;
      }
      const [x, y] = this.xy(position);
      this.drone.setAttribute("cx", x.toFixed(0));
      this.drone.setAttribute("cy", y.toFixed(0));
      this.drone.setAttribute("visibility", "visible");
      if (yawDeg !== null && yawDeg !== undefined) {
        const a = (yawDeg * Math.PI) / 180;
        this.heading.setAttribute("x1", x.toFixed(0));
        this.heading.setAttribute("y1", y.toFixed(0));
        this.heading.setAttribute("x2", (x + 45 * Math.cos(a)).toFixed(0));
        this.heading.setAttribute("y2", (y - 45 * Math.sin(a)).toFixed(0));
        this.heading.setAttribute("visibility", "visible");
      }
      if (flying) {
        const last = this.points[this.points.length - 1];
        if (!last || Math.hypot(last[0] - position[0], last[1] - position[1]) > 0.05) {
          this.points.push(position);
          if (this.points.length > 2000) this.points.shift();
          this.track.setAttribute("points", this.pointsText(this.points));
        }
      }
    }
  }

  return { View };
})();
