#!/usr/bin/env node
// Drives motiond's viewer page in Debian's chromium (headless, WebGL2 on SwiftShader) through
// playwright-core. Usage: viewer_page.test.js URL CHROMIUM OUT.json SCREENSHOT.png
// Checks: no console errors or page errors; the skeleton moves (two screenshots of the 3D
// canvas differ); "wave right hand" typed + Say gets an ok reply that the page shows, and the
// page's timeline lists it; an unknown action shows the daemon's known actions; the robot the
// daemon drives is drawn (its links from /motion/robot/transforms, green pixels in the canvas
// that go away when its checkbox is cleared). Writes the
// reply and the page's pose arrival times to OUT.json for latency.py.
"use strict";
const fs = require("fs");
const assert = require("assert");
const { chromium } = require("playwright-core");

const [url, executablePath, outFile, shotFile] = process.argv.slice(2);

// Pixels of the robot's colours (green dominant) in a PNG screenshot, counted in the page.
async function greenPixels(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
      if (d[i + 1] > 90 && d[i + 1] > 1.3 * d[i] && d[i + 1] > 1.3 * d[i + 2]) n++;
    return n;
  }, png.toString("base64"));
}

async function waitFor(page, fn, arg, ms, what) {
  try {
    return await page.waitForFunction(fn, arg, { timeout: ms, polling: 50 });
  } catch (e) {
    throw new Error(`timeout after ${ms} ms: ${what}`);
  }
}

(async () => {
  const browser = await chromium.launch({
    executablePath,
    headless: true,
    args: ["--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
           "--no-sandbox"],
  });
  const errors = [];
  try {
    const page = await browser.newPage({ viewport: { width: 1100, height: 620 } });
    page.on("console", (m) => m.type() === "error" && errors.push(`console: ${m.text()}`));
    page.on("pageerror", (e) => errors.push(`page error: ${e.message}`));
    page.on("requestfailed", (r) => errors.push(`request failed: ${r.url()}`));
    // `?probe`: the page's latency probe worker (src/probe.js), for latency.py's stage split.
    const res = await page.goto(`${url}?probe`, { waitUntil: "load" });
    assert.strictEqual(res.status(), 200, "GET / status");
    const webgl2 = await page.evaluate(() => !!document.createElement("canvas").getContext("webgl2"));
    assert.ok(webgl2, "WebGL2 is available (SwiftShader)");
    await waitFor(page, () => window.viewer && window.viewer.poses > 25, null, 20000, "poses in the page");

    // Moving skeleton: the canvas changes between two moments.
    const canvas = page.locator("#scene");
    const a = await canvas.screenshot();
    await page.waitForTimeout(800);
    const b = await canvas.screenshot();
    assert.ok(!a.equals(b), "two screenshots of the 3D view 0.8 s apart are identical");

    // The robot: link frames from the daemon's FrameTransforms, drawn in its greens; clearing
    // its checkbox removes them (so the pixels counted are the robot's, not the scene's).
    await waitFor(page, () => window.viewer.robot && window.viewer.robot.updates > 25, null, 10000,
                  "robot transforms in the page");
    const robot = await page.evaluate(() => window.viewer.robot);
    assert.ok(robot.links >= 20, `robot links drawn: ${robot.links}`);
    assert.ok(await page.isVisible("#robot-toggle"), "robot checkbox shown");
    const shown = await greenPixels(page, b);
    await page.uncheck("#show-robot");
    await page.waitForTimeout(200);
    const hidden = await greenPixels(page, await canvas.screenshot());
    await page.check("#show-robot");
    // (Hidden, a few remain: the axes' green y line, wider when a software renderer draws at
    // half resolution.)
    assert.ok(shown > 500 && hidden < shown / 10,
              `robot pixels: ${shown} shown, ${hidden} with the robot hidden`);

    // A typed command reaches the daemon and comes back as a reply and on the timeline.
    await page.fill("#text", "wave right hand");
    await page.fill("#seconds", "30");
    await page.click("#say");
    await waitFor(page, () => window.viewer.replies.length >= 1, null, 5000, "reply to say");
    const say = await page.evaluate(() => window.viewer.replies[0].reply);
    assert.strictEqual(say.ok, true, `say reply: ${JSON.stringify(say)}`);
    assert.strictEqual(say.text, "wave right hand");
    const replyText = await page.textContent("#reply");
    assert.match(replyText, /wave right hand/, "reply shown");
    await waitFor(page, (id) => {
      const t = window.viewer.timeline;
      return t && t.current_segment_id === id &&
        document.getElementById("timeline").textContent.includes("wave right hand");
    }, say.segment_id, 10000, "timeline shows the new segment as current");
    await waitFor(page, (id) => document.getElementById("now").textContent.startsWith(`#${id} `),
                  say.segment_id, 5000, "3D view label shows the new segment");

    // An action the model does not know: the error and the known actions are shown.
    await page.fill("#text", "juggle three balls");
    await page.click("#queue");
    await waitFor(page, () => window.viewer.replies.length >= 2, null, 5000, "reply to queue");
    const bad = await page.evaluate(() => window.viewer.replies[1].reply);
    assert.strictEqual(bad.ok, false);
    assert.strictEqual(bad.error.code, "unknown_action");
    const known = await page.locator("#known button").allTextContents();
    assert.ok(known.length >= 3 && known.every((k) => bad.error.known_actions.includes(k)),
              `known actions shown: ${known}`);
    assert.match(await page.getAttribute("#reply", "class"), /err/);

    // Poses for the latency comparison, then a picture for the docs.
    await page.waitForTimeout(4000);
    await page.fill("#text", "");
    await page.screenshot({ path: shotFile });
    const state = await page.evaluate(() => ({ arrivals: window.viewer.arrivals,
                                              poses: window.viewer.poses,
                                              jerk: window.viewer.jerk.length,
                                              frames: window.viewer.frames,
                                              longtasks: window.viewer.longtasks,
                                              probe: window.viewer.probe,
                                              software_gl: window.viewer.software_gl }));
    assert.ok(state.jerk > 50, `jerk plot samples: ${state.jerk}`);
    assert.deepStrictEqual(errors, [], "console/page errors");
    fs.writeFileSync(outFile + ".tmp", JSON.stringify({ say_reply: say, arrivals: state.arrivals,
                                                       frames: state.frames,
                                                       longtasks: state.longtasks,
                                                       probe: state.probe,
                                                       software_gl: state.software_gl }));
    fs.renameSync(outFile + ".tmp", outFile);
    console.log(`viewer page: robot ${robot.links} links, ${shown} robot pixels (${hidden} hidden); ` +
                `${state.poses} poses, say -> segment ${say.segment_id} on the ` +
                `timeline, unknown action -> ${known.length} known actions shown, ` +
                `${state.jerk} jerk samples, no console errors; screenshot ${shotFile}`);
  } finally {
    await browser.close();
  }
})().catch((e) => {
  console.error(`viewer page FAILED: ${e.stack || e}`);
  process.exit(1);
});
