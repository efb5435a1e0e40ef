// Drives armplan's page in headless Chromium (puppeteer-core, /usr/bin/chromium) for
// tests/integration/test_view_page.py: loads it, presses Home, then Grab nearest with a place
// position, samples the rendered joint angles every 10 ms while the arm moves, screenshots it
// mid-grab, and prints one JSON report on stdout.
//
//   NODE_PATH=scripts/node/node_modules node tests/integration/view_page.cjs '{"url": ...}'
//
// Options (JSON): url, screenshot (PNG path), place [x, y, z] (m), token (optional),
// timeout_s (whole run).
const puppeteer = require('puppeteer-core');

const options = JSON.parse(process.argv[2]);
const report = { console_errors: [], page_errors: [], failed_requests: [], samples: [],
                 grab_events: [], outcome: null, home_message: '', topics: {}, screenshot: null };

async function main() {
  const browser = await puppeteer.launch({
    executablePath: '/usr/bin/chromium',
    headless: true,
    // WebGL without a GPU: ANGLE on SwiftShader.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
           '--window-size=1280,800'],
  });
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: 1280, height: 800 });
    page.on('console', (m) => { if (m.type() === 'error') report.console_errors.push(m.text()); });
    page.on('pageerror', (e) => report.page_errors.push(String(e)));
    page.on('requestfailed', (r) => {
      // The event stream and a grab's stream are cut when the browser closes: not a failure.
      if (!closing) report.failed_requests.push(`${r.url()}: ${r.failure()?.errorText}`);
    });
    if (options.token) {
      await page.evaluateOnNewDocument((t) => sessionStorage.setItem('armplan.token', t),
                                       options.token);
    }
    await page.goto(options.url, { waitUntil: 'load' });
    await page.waitForFunction(() => window.armplanView && window.armplanView.ready, { timeout: 30000 });
    // Telemetry flowing: the joints have been set from the hub at least once.
    await page.waitForFunction(() => window.armplanView.jointStampMs > 0, { timeout: 30000 });

    await page.click('#home');
    await page.waitForFunction(() => {
      const m = document.getElementById('message').textContent;
      return m && m !== 'homing';
    }, { timeout: 120000 });
    report.home_message = await page.$eval('#message', (e) => e.textContent);

    // A Chromium trace of the grab, for looking into the page's stalls (options.trace: a path).
    if (options.trace) {
      await page.tracing.start({path: options.trace,
                                categories: ['devtools.timeline', 'v8', 'blink', 'toplevel',
                                             'disabled-by-default-devtools.timeline']});
    }
    // The page's own sampler: what the arm model holds, and when (the page's clock).
    await page.evaluate(() => {
      window.__samples = [];
      window.__timing = [];
      // Main-thread tasks over 50 ms (Long Tasks API): a stall of the sampler without one is
      // the renderer process not getting the CPU, not the page's own work.
      window.__long = [];
      new PerformanceObserver((list) => {
        for (const e of list.getEntries()) {
          window.__long.push([performance.timeOrigin + e.startTime, e.duration]);
        }
      }).observe({type: 'longtask'});

      window.__sampler = setInterval(() => {
        const v = window.armplanView;
        window.__samples.push([Date.now(), ...v.jointAnglesRad]);
        // Where the shown read has been: read, sent, received, set; the last frame drawn.
        window.__timing.push([...v.jointTiming, v.jointStampMs, v.renderAtMs, v.renderMs]);
      }, 10);
    });
    const [x, y, z] = options.place;
    await page.type('#place-x', String(x));
    await page.type('#place-y', String(y));
    await page.$eval('#place-z', (e, v) => { e.value = v; }, String(z));
    await page.click('#grab');
    // Mid-grab (the arm at the cylinder, targets and plan drawn): the screenshot.
    await page.waitForFunction(() => window.armplanView.grabEvents.some(
      (e) => e.state === 'GRAB_STATE_LIFT' || e.final), { timeout: options.timeout_s * 1000 });
    await page.screenshot({ path: options.screenshot });
    report.screenshot = options.screenshot;
    await page.waitForFunction(() => window.armplanView.grabOutcome !== null,
                               { timeout: options.timeout_s * 1000 });
    await page.evaluate(() => clearInterval(window.__sampler));
    if (options.trace) await page.tracing.stop();
    report.samples = await page.evaluate(() => window.__samples);
    report.timing = await page.evaluate(() => window.__timing);
    report.long_tasks = await page.evaluate(() => window.__long);
    report.software_webgl = await page.evaluate(() => window.armplanView.softwareWebGl);
    report.grab_events = await page.evaluate(() => window.armplanView.grabEvents);
    report.outcome = await page.evaluate(() => window.armplanView.grabOutcome);
    await page.waitForFunction(() => window.armplanView.grabStreamEnded, { timeout: 30000 });
    report.grab_stream_ended = true;
    report.topics = await page.evaluate(() => window.armplanView.topics);
    report.timeline = await page.$$eval('#timeline li', (lis) => lis.map((l) => l.textContent));
    report.targets = await page.$$eval('#targets li', (lis) => lis.map((l) => l.textContent));
  } finally {
    closing = true;
    await browser.close();
  }
}

let closing = false;
const timer = setTimeout(() => {
  report.error = `timed out after ${options.timeout_s} s`;
  console.log(JSON.stringify(report));
  process.exit(1);
}, options.timeout_s * 1000 + 60000);
main().then(() => {
  clearTimeout(timer);
  console.log(JSON.stringify(report));
}).catch((e) => {
  clearTimeout(timer);
  report.error = String(e && e.stack || e);
  console.log(JSON.stringify(report));
  process.exit(1);
});
