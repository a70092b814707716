// Opens geolab's web page in headless Chromium and checks it as a student would see it.
//
//   node web/check.mjs URL OUT_DIR LESSON...     (GEOLAB_WEB_SIZE=1920x1080 for a larger page)
//
// For each lesson it opens URL?lesson=ID&step=1&fresh (a1 also on builtin:bumpy), waits
// for the lab to say what it shows (the body's data-geolab: `shown ID MESH` or
// `error: …`; a run the page holds back as long, `held: …`, is started with
// Ctrl+Enter), takes a screenshot (OUT_DIR/web-ID.png, 1280×800) and gathers the
// console's errors. On a1 it also exports the run (Ctrl+E: the zip download is saved
// in OUT_DIR) and drops an OBJ file on the page. Writes OUT_DIR/web.json: per page its
// state, the seconds until the lab drew its first frame (load) and until the run was
// shown, the run's timings and the console errors. Exit status 0 when it could drive
// the browser at all; the verdict is the caller's (tests/web.rs).
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";
import { join } from "node:path";

const [url, out, ...lessons] = process.argv.slice(2);
// The page's size: 1280×800 unless GEOLAB_WEB_SIZE says otherwise (1920x1080).
const [width, height] = (process.env.GEOLAB_WEB_SIZE || "1280x800").split("x").map(Number);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  // The machine's network is closed: no background connections. SwiftShader gives
  // WebGL2 (and WebGPU where Chromium has it) without a GPU.
  args: ["--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
         "--use-angle=swiftshader", "--ignore-gpu-blocklist"],
});
// A student's two other ways in and out: Ctrl+E exports the run (one zip download),
// and an OBJ dropped on the page becomes the mesh (a unit cube, its own file).
async function exportAndDrop(page) {
  const found = {};
  await page.focus("#geolab_canvas"); // the canvas has the keyboard
  const [download] = await Promise.all([
    page.waitForEvent("download", { timeout: 30000 }).catch(() => null),
    page.keyboard.press("Control+E"),
  ]);
  if (download) {
    found.export_zip = join(out, download.suggestedFilename());
    await download.saveAs(found.export_zip);
  }
  const cube = ["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 0 0 1", "v 1 0 1", "v 1 1 1", "v 0 1 1",
    "f 1 4 3 2", "f 5 6 7 8", "f 1 2 6 5", "f 2 3 7 6", "f 3 4 8 7", "f 4 1 5 8"].join("\n") + "\n";
  await page.evaluate((text) => {
    const canvas = document.getElementById("geolab_canvas");
    const data = new DataTransfer();
    data.items.add(new File([text], "dropped_cube.obj", { type: "model/obj" }));
    for (const type of ["dragenter", "dragover", "drop"]) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: data, bubbles: true, cancelable: true }));
    }
  }, cube);
  await page.waitForFunction(() => /^(shown a1 dropped_cube|error)/.test(document.body.dataset.geolab),
    null, { timeout: 30000, polling: 100 }).catch(() => {});
  found.dropped_state = await page.evaluate(() => document.body.dataset.geolab);
  await page.waitForTimeout(700);
  return found;
}

const pages = [];
const visits = lessons.map((id) => ({ id, query: `lesson=${id}&step=1&fresh` }));
visits.unshift({ id: "a1-bumpy", query: "lesson=a1&mesh=builtin:bumpy&fresh" });
// A sweep preset (nine runs) in the Sweep view, on the page's one thread.
visits.push({ id: "a2-sweep", query: "lesson=a2&sweep=lambda&fresh" });
for (const visit of visits) {
  const page = await browser.newPage({ viewport: { width, height } });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const t0 = Date.now();
  await page.goto(`${url}?${visit.query}`);
  let load = null, state = null, held = null;
  try {
    await page.waitForFunction(() => document.getElementById("status").hidden
      || document.body.dataset.geolab.startsWith("error"), null, { timeout: 60000, polling: 50 });
    load = (Date.now() - t0) / 1000;
    await page.waitForFunction(() => /^(shown|error|held)/.test(document.body.dataset.geolab),
      null, { timeout: 60000, polling: 100 });
    // A long run waits for Run in the web page: press it as a student would.
    held = await page.evaluate(() => document.body.dataset.geolab);
    if (held.startsWith("held")) {
      await page.focus("#geolab_canvas");
      await page.keyboard.press("Control+Enter");
      await page.waitForFunction(() => /^(shown|error)/.test(document.body.dataset.geolab),
        null, { timeout: 240000, polling: 100 });
    } else {
      held = null;
    }
  } catch (e) {
    errors.push(`timed out: ${e.message.split("\n")[0]}`);
  }
  const shown = (Date.now() - t0) / 1000;
  state = await page.evaluate(() => document.body.dataset.geolab);
  const timings = await page.evaluate(() => document.body.dataset.geolabTimings || "");
  const sweep = await page.evaluate(() => document.body.dataset.geolabSweep || "");
  // Two frames more, so that the picture is the one after the run arrived.
  await page.waitForTimeout(700);
  await page.screenshot({ path: join(out, `web-${visit.id}.png`) });
  const result = { id: visit.id, query: visit.query, state, held, load_secs: load, shown_secs: shown, timings, sweep, errors };
  if (visit.id === "a1-bumpy" && state.startsWith("shown")) {
    Object.assign(result, await exportAndDrop(page));
    await page.screenshot({ path: join(out, "web-a1-dropped.png") });
  }
  pages.push(result);
  console.log(`${visit.id}: ${state} (load ${load} s, shown ${shown.toFixed(1)} s)${errors.length ? ` errors: ${errors.join(" | ")}` : ""}`);
  await page.close();
}
await browser.close();
writeFileSync(join(out, "web.json"), JSON.stringify(pages, null, 2));
