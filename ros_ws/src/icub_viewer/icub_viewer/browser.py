"""Headless Chromium from Debian's package, driven by playwright (tests and the benchmark).

playwright's own browser download is not used (`playwright install` needs a download site):
it drives the system's /usr/bin/chromium, which scripts/setup.sh installs. Each launch gets
a fresh profile directory, and the flags keep the browser from reaching out to the network
(no background updates, sync or QUIC) and from needing a GPU or a sandbox (root, no display).
"""
from __future__ import annotations

import contextlib
import os
import tempfile

CHROMIUM = os.environ.get('ICUB_CHROMIUM', '/usr/bin/chromium')
FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync')


@contextlib.contextmanager
def headless_chromium(width: int = 1280, height: int = 1000):
    """A playwright BrowserContext of a fresh headless Chromium; closed on exit. Its
    `profile_dir` names the profile, which is on each of that browser's command lines."""
    from playwright.sync_api import sync_playwright
    if not os.access(CHROMIUM, os.X_OK):
        raise FileNotFoundError(f'no Chromium at {CHROMIUM}: run scripts/setup.sh (it installs Debian\'s chromium)')
    with tempfile.TemporaryDirectory(prefix='icub-viewer-chromium-') as profile, sync_playwright() as playwright:
        # playwright takes the profile directory itself (it refuses --user-data-dir in args).
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=list(FLAGS),
            viewport={'width': width, 'height': height})
        context.profile_dir = profile
        try:
            yield context
        finally:
            context.close()
