// The browser test's driver: opens the page (served at URL) in Debian's headless Chromium, whose
// SwiftShader adapter offers WebGPU without a GPU, renders the cases below through the page's
// own `window.hartPage.frame`, and writes what came back (counters, waves, the image the page
// read from its storage buffer) to OUT as JSON, for tests/web_page.rs to compare with the
// golden model. Usage: node run.mjs URL OUT [CHROMIUM]
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";

const [url, out, exe = "/usr/bin/chromium"] = process.argv.slice(2);
// Small frames: SwiftShader is some ten times slower than lavapipe.
const cases = [
  { scene: "cloth", request: { frame: 0, kernel: "fast", depth: 2, width: 64, height: 40 } },
  { scene: "cloth", request: { frame: 5, kernel: "fast", depth: 2, width: 64, height: 40 } },
  { scene: "drape", request: { frame: 3, kernel: "fast", depth: 1, width: 48, height: 30, rebuild: "refit" } },
  { scene: "cloth", request: { frame: 2, kernel: "emulate", depth: 1, width: 32, height: 20 } },
  // Files dropped onto the page (web_test.sh serves tests/data beside it), through the loaders.
  { files: ["tests/data/gltf/Fox.glb"], request: { frame: 4, kernel: "fast", depth: 1, width: 48, height: 30 } },
  {
    files: ["tests/data/ply/cloth_funnel_227.ply", "tests/data/ply/cloth_funnel_228.ply"],
    request: { frame: 1, kernel: "emulate", depth: 0, width: 24, height: 16 },
  },
];
// Bad files dropped onto the page: the page must refuse each with the loader's message naming
// the file (tests/web_page.rs loads the same bytes natively and compares the messages).
const refusals = [
  { name: "broken.ply", text: "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n" },
  { name: "notes.txt", text: "not a mesh\n" },
];

const browser = await chromium.launch({
  executablePath: exe,
  headless: true,
  args: [
    "--no-sandbox", "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--enable-unsafe-webgpu", "--disable-gpu-watchdog",
  ],
});
let failed = false;
try {
  const page = await browser.newPage();
  page.on("console", (m) => console.log(`page: ${m.text().slice(0, 500)}`));
  page.on("pageerror", (e) => console.log(`page error: ${e}`));
  await page.goto(`${url}/index.html?animate=0`);
  await page.waitForFunction(() => window.hartPage, null, { timeout: 120_000 });
  const info = await page.evaluate(() => ({ adapter: window.hartPage.adapter, error: window.hartPage.error, limits: window.hartPage.limits }));
  if (info.error) throw new Error(`the page found no WebGPU device: ${info.error}`);
  console.log(`web test: ${info.adapter}`);
  const results = [];
  for (const c of cases) {
    const t0 = Date.now();
    const r = await page.evaluate(async (c) => {
      if (c.files) await window.hartPage.drop(c.files);
      else window.hartPage.setScene(c.scene);
      return await window.hartPage.frame(c.request);
    }, c);
    const counters = r.waves.map((w) => `${w.kind} ${w.rays} rays, ${w.stats.trv_steps} TRV / ${w.stats.ist_steps} IST steps`);
    const hit = r.trv_l1_hit_rate == null ? "" : `, TRV L1 ${(100 * r.trv_l1_hit_rate).toFixed(1)}%`;
    console.log(`web test: ${c.scene || c.files.join(" ")} frame ${r.frame} ${c.request.kernel} ${r.width}x${r.height} D=${r.depth}: ${r.rays} rays${hit} (${Date.now() - t0} ms): ${counters.join("; ")}`);
    results.push({ scene: c.scene, files: c.files, request: c.request, result: r });
  }
  const refused = [];
  for (const f of refusals) {
    const error = await page.evaluate(async (f) => {
      try {
        await window.hartPage.drop([f]);
        return null;
      } catch (e) {
        return String(e);
      }
    }, f);
    if (error == null) throw new Error(`the page loaded ${f.name}, a bad file`);
    console.log(`web test: dropping ${f.name} refused: ${error}`);
    refused.push({ ...f, error });
  }
  writeFileSync(out, JSON.stringify({ adapter: info.adapter, limits: info.limits, results, refused }));
  // The README's picture of the page: HART_WEB_SCREENSHOT=path.png.
  if (process.env.HART_WEB_SCREENSHOT) {
    await page.setViewportSize({ width: 1100, height: 680 });
    await page.evaluate(async () => {
      window.hartPage.setScene("drape");
      for (const [id, v] of [["scene", "drape"], ["kernel", "emulate"], ["depth", "2"]]) document.getElementById(id).value = v;
      await window.hartPage.frame({ frame: 14, kernel: "emulate", depth: 2, width: 320, height: 200 });
    });
    await page.screenshot({ path: process.env.HART_WEB_SCREENSHOT });
  }
} catch (e) {
  console.error(`web test: ${e}`);
  failed = true;
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
