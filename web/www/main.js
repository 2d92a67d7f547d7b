// The page: a hart instance on this page's WebGPU device, the controls, and the frame loop.
// `window.hartPage` is what the browser test drives (web/test/run.mjs).
import init, { start, Hart } from "./pkg/hart_web.js";

const $ = (id) => document.getElementById(id);
const status = (text, error = false) => {
  $("status").textContent = text;
  $("status").className = error ? "error" : "";
};

function request(frame) {
  const [width, height] = $("resolution").value.split("x").map(Number);
  return {
    frame,
    kernel: $("kernel").value,
    depth: Number($("depth").value),
    kt_ki: Number($("kt_ki").value),
    width,
    height,
    rebuild: $("rebuild").value,
    forced: $("forced").checked,
    memory_waits: $("memory_waits").checked,
  };
}

function show(hart, r) {
  const canvas = $("image");
  if (canvas.width !== r.width || canvas.height !== r.height) {
    canvas.width = r.width;
    canvas.height = r.height;
  }
  const rgba = new Uint8ClampedArray(hart.pixels());
  canvas.getContext("2d").putImageData(new ImageData(rgba, r.width, r.height), 0, 0);
  const pct = (x) => (x == null ? "–" : (100 * x).toFixed(1) + "%");
  const num = (x, d = 2) => (x == null ? "–" : x.toFixed(d));
  const rows = [
    ["frame", r.frame],
    ["triangles", r.triangles.toLocaleString()],
    ["rays", r.rays.toLocaleString()],
    ["waves", r.waves.length],
    ["TRV steps / ray", num(r.trv_steps_per_ray)],
    ["IST steps / ray", num(r.ist_steps_per_ray)],
    ["TRV L1 hit rate", pct(r.trv_l1_hit_rate)],
    ["TRV L2 hit rate", pct(r.trv_l2_hit_rate)],
    ["IST L1 hit rate", pct(r.ist_l1_hit_rate)],
    ["rebuild (ms)", r.rebuilt ? num(r.rebuild_ms, 1) : "refit"],
    ["GTU (ms)", num(r.gtu.ms, 1)],
    ["trace (ms)", num(r.trace_ms, 1)],
    ["trace, device (ms)", num(r.device_trace_ms, 1)],
    ["shade (ms)", num(r.shade_ms, 1)],
    ["frame (ms)", num(r.frame_ms, 1)],
  ];
  $("stats").tBodies[0].innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
}

async function main() {
  await init();
  const params = new URLSearchParams(location.search);
  const first = params.get("scene") || "cloth";
  let hart;
  try {
    hart = await start(first);
  } catch (e) {
    status(`no WebGPU device: ${e}`, true);
    window.hartPage = { error: String(e) };
    return;
  }
  for (const name of Hart.scenes()) {
    const o = document.createElement("option");
    o.textContent = name;
    o.selected = name === first;
    $("scene").append(o);
  }
  let frame = 0;
  let busy = null;
  // One frame at a time; the loop and the test both go through here.
  const render = async (req) => {
    while (busy) await busy;
    let done;
    busy = new Promise((r) => (done = r));
    try {
      const r = JSON.parse(await hart.frame(JSON.stringify(req)));
      show(hart, r);
      status(`${hart.scene()} on ${hart.adapter()}`);
      return r;
    } finally {
      busy = null;
      done();
    }
  };
  const reset = () => { frame = 0; };
  $("scene").onchange = async () => {
    while (busy) await busy;
    try { hart.set_scene($("scene").value); reset(); } catch (e) { status(String(e), true); }
  };
  for (const id of ["kernel", "depth", "kt_ki", "resolution", "rebuild", "forced", "memory_waits"]) $(id).onchange = reset;

  const canvas = $("image");
  // Files dropped onto the image: one .glb, or key frames of one mesh. Resolves to the scene's
  // name, or rejects with the loader's message (also on the status line).
  const load = async (files) => {
    while (busy) await busy;
    try {
      for (const f of files) hart.add_file(f.name, new Uint8Array(await f.arrayBuffer()));
      const name = hart.load_dropped();
      status(`loaded ${name}`);
      reset();
      return name;
    } catch (err) {
      status(String(err), true);
      throw err;
    }
  };
  let dropped = null;
  canvas.ondragover = (e) => { e.preventDefault(); canvas.classList.add("drop"); };
  canvas.ondragleave = () => canvas.classList.remove("drop");
  canvas.ondrop = (e) => {
    e.preventDefault();
    canvas.classList.remove("drop");
    dropped = load([...e.dataTransfer.files]);
    dropped.catch(() => {});
  };

  window.hartPage = {
    adapter: hart.adapter(),
    limits: JSON.parse(hart.limits()),
    setScene: (name) => hart.set_scene(name),
    // Renders one frame of `req` (a FrameRequest) and returns its result with the image.
    frame: async (req) => {
      const r = await render(req);
      return { ...r, rgba: Array.from(hart.pixels()) };
    },
    stop: () => { $("run").checked = false; },
    // Drops files onto the image, as a user would: each a URL to fetch, or `{ name, text }`.
    // Resolves to the scene's name, or rejects with the loader's message.
    drop: async (files) => {
      const dt = new DataTransfer();
      for (const f of files) {
        if (typeof f === "string") dt.items.add(new File([await (await fetch(f)).arrayBuffer()], f.split("/").pop()));
        else dt.items.add(new File([f.text], f.name));
      }
      canvas.dispatchEvent(new DragEvent("drop", { dataTransfer: dt, cancelable: true }));
      return await dropped;
    },
  };

  const loop = async () => {
    if ($("run").checked) {
      try {
        await render(request(frame));
        frame = (frame + 1) % hart.frames();
      } catch (e) {
        status(String(e), true);
        $("run").checked = false;
      }
    }
    requestAnimationFrame(loop);
  };
  if (params.get("animate") === "0") $("run").checked = false;
  requestAnimationFrame(loop);
}

main();
