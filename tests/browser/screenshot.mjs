// The README's picture of the live view: a screenshot of the page while it refines.
//
//   node screenshot.mjs URL SPP OUT.png
//
// With `kinescope watch SCENE --serve` answering at URL (start it, then run this before
// the first render ends): waits until the image at SPP samples per pixel is on screen,
// and saves the page as OUT.png. Not a test: run by hand to refresh
// docs/images/live-view.png.
import { chromium } from "playwright-core";

const [url, spp, out] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu"],
});
const page = await browser.newPage({ viewport: { width: 1000, height: 560 } });
await page.goto(url);
await page.waitForFunction((n) => {
  const img = document.getElementById("view");
  return document.getElementById("s-spp").textContent.startsWith(n + " /") &&
    img.dataset.url && img.dataset.url.startsWith("/pass/") && img.complete && img.naturalWidth > 0;
}, spp, { timeout: 120000 });
await page.waitForTimeout(150);
await page.screenshot({ path: out });
await browser.close();
