// The live view in a real browser: headless Chromium, driven by playwright-core.
//
//   node live.mjs URL SCENE EDIT BROKEN FRAMES SCREENSHOT
//
// With `kinescope watch SCENE --serve` answering at URL: waits for the first render to
// be displayed, saves EDIT over SCENE and checks that the displayed image changes, saves
// BROKEN and checks that its error (file:line:column) shows over the last image, saves
// the first text again and checks that the error goes; then saves FRAMES (a scene of
// three frames) and checks that all three are marked done and that play steps through
// them. A screenshot of the page with the error goes to SCREENSHOT. Exits 0 on success,
// 1 on a failed check, 2 on the deadline.
import { chromium } from "playwright-core";
import fs from "node:fs";
import path from "node:path";

const [url, scene, editFile, brokenFile, framesFile, screenshot] = process.argv.slice(2);
const STEP_MS = Number(process.env.BROWSER_STEP_MS || 60000);
setTimeout(() => { console.error("deadline passed"); process.exit(2); }, 6 * STEP_MS + 30000).unref();

const original = fs.readFileSync(scene, "utf8");
function save(text) {
  const tmp = path.join(path.dirname(scene), ".scene.tmp");
  fs.writeFileSync(tmp, text);
  fs.renameSync(tmp, scene);
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
});
let failed = false;
try {
  const page = await browser.newPage({ viewport: { width: 900, height: 620 } });
  page.on("pageerror", (e) => { console.error("page error:", e.message); failed = true; });
  await page.goto(url);

  // The mean colour of the displayed image, read back through a canvas.
  const shown = () => page.evaluate(() => {
    const img = document.getElementById("view");
    if (!img.naturalWidth) return null;
    const c = document.createElement("canvas");
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    const m = [0, 0, 0];
    for (let i = 0; i < d.length; i += 4) for (let k = 0; k < 3; k++) m[k] += d[i + k];
    const n = d.length / 4;
    return { url: img.dataset.url, width: c.width, mean: m.map((v) => v / n) };
  });
  // Waits until the final image of render `generation` is on screen.
  const finalOf = async (generation) => {
    await page.waitForFunction((g) => {
      const img = document.getElementById("view");
      const u = img.dataset.url || "";
      return u.startsWith("/pass/" + g + "/") && img.dataset.final === "true" &&
        img.complete && img.naturalWidth > 0;
    }, generation, { timeout: STEP_MS });
    return shown();
  };

  const first = await finalOf(1);
  console.log("first render shown:", JSON.stringify(first));
  save(fs.readFileSync(editFile, "utf8"));
  const second = await finalOf(2);
  console.log("edited render shown:", JSON.stringify(second));
  const diff = Math.max(...first.mean.map((v, k) => Math.abs(v - second.mean[k])));
  if (!(diff > 5)) { console.error("the displayed image did not change:", diff); failed = true; }

  save(fs.readFileSync(brokenFile, "utf8"));
  await page.waitForSelector("#error:not([hidden])", { timeout: STEP_MS });
  const error = await page.textContent("#error");
  console.log("error shown:", error);
  if (!/scene\.ron:\d+:\d+: /.test(error)) { console.error("no file:line:column in", error); failed = true; }
  const still = await shown();
  if (!still || still.url !== second.url) { console.error("the last good image is gone:", still); failed = true; }
  await page.screenshot({ path: screenshot });

  save(original);
  await page.waitForSelector("#error", { state: "hidden", timeout: STEP_MS });
  await finalOf(3);
  console.log("error cleared by the fix; render 3 shown");

  save(fs.readFileSync(framesFile, "utf8"));
  await page.waitForFunction(() => document.querySelectorAll("#ticks i.done").length === 3 &&
    document.getElementById("s-time").textContent.includes("(done)"), null, { timeout: STEP_MS });
  if (await page.isHidden("#frames")) { console.error("no frame controls for 3 frames"); failed = true; }
  await page.click("#play");
  for (const f of [1, 2, 0]) {
    await page.waitForFunction((n) => (document.getElementById("view").dataset.url || "")
      .startsWith("/frames/" + n + ".png") && document.getElementById("slider").value === String(n),
      f, { timeout: STEP_MS });
  }
  await page.click("#play");
  console.log("play stepped through frames 1, 2, 0");
} catch (e) {
  console.error(e.message);
  failed = true;
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
