// Opens geolab's web page in headless Chromium and checks it as a student would see it.
//
//   node web/check.mjs URL OUT_DIR LESSON...
//
// For each lesson it opens URL?lesson=ID&step=1&fresh (a1 also on builtin:bumpy), waits
// for the lab to say what it shows (the body's data-geolab: `shown ID MESH` or
// `error: …`), takes a 1280×800 screenshot (OUT_DIR/web-ID.png) and gathers the
// console's errors. Writes OUT_DIR/web.json: per page its state, the seconds until the
// lab drew its first frame (load) and until the run was shown, the run's timings and
// the console errors. Exit status 0 when it could drive the browser at all; the
// verdict is the caller's (tests/web.rs).
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";
import { join } from "node:path";

const [url, out, ...lessons] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  // The machine's network is closed: no background connections. SwiftShader gives
  // WebGL2 (and WebGPU where Chromium has it) without a GPU.
  args: ["--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
         "--use-angle=swiftshader", "--ignore-gpu-blocklist"],
});
const pages = [];
const visits = lessons.map((id) => ({ id, query: `lesson=${id}&step=1&fresh` }));
visits.unshift({ id: "a1-bumpy", query: "lesson=a1&mesh=builtin:bumpy&fresh" });
for (const visit of visits) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const t0 = Date.now();
  await page.goto(`${url}?${visit.query}`);
  let load = null, state = null;
  try {
    await page.waitForFunction(() => document.getElementById("status").hidden
      || document.body.dataset.geolab.startsWith("error"), null, { timeout: 60000, polling: 50 });
    load = (Date.now() - t0) / 1000;
    await page.waitForFunction(() => /^(shown|error)/.test(document.body.dataset.geolab),
      null, { timeout: 240000, polling: 100 });
  } catch (e) {
    errors.push(`timed out: ${e.message.split("\n")[0]}`);
  }
  const shown = (Date.now() - t0) / 1000;
  state = await page.evaluate(() => document.body.dataset.geolab);
  const timings = await page.evaluate(() => document.body.dataset.geolabTimings || "");
  // Two frames more, so that the picture is the one after the run arrived.
  await page.waitForTimeout(700);
  await page.screenshot({ path: join(out, `web-${visit.id}.png`) });
  pages.push({ id: visit.id, query: visit.query, state, load_secs: load, shown_secs: shown, timings, errors });
  console.log(`${visit.id}: ${state} (load ${load} s, shown ${shown.toFixed(1)} s)${errors.length ? ` errors: ${errors.join(" | ")}` : ""}`);
  await page.close();
}
await browser.close();
writeFileSync(join(out, "web.json"), JSON.stringify(pages, null, 2));
