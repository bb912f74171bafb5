"""Command-line manners: every script answers --help from its header at once, before any
setup or start (so `scripts/demo.sh --help` neither installs nor starts a graph)."""
import subprocess
import time

import pytest
from rosgraph import ROOT

SCRIPTS = sorted(p.name for p in (ROOT / 'scripts').glob('*.sh') if p.name != 'env.sh')


@pytest.mark.parametrize('script', SCRIPTS)
def test_help_comes_first(script):
    stamp = ROOT / '.venv' / '.setup-stamp'
    stamp_before = stamp.stat().st_mtime_ns if stamp.exists() else None
    started = time.monotonic()
    result = subprocess.run(['bash', str(ROOT / 'scripts' / script), '--help'], capture_output=True,
                            text=True, timeout=30, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert time.monotonic() - started < 30, 'help took long: did the script start something?'
    assert result.stdout.strip(), f'{script} printed no help'
    assert 'setup: installing' not in result.stdout + result.stderr, f'{script} ran setup before its help'
    assert (stamp.stat().st_mtime_ns if stamp.exists() else None) == stamp_before, f'{script} ran setup'


@pytest.mark.parametrize('args, reason', [(['FLY KITE'], 'unknown words FLY, KITE'),
                                          (['USE KNIFE', 'SPOON'], "unknown tool 'SPOON'")])
def test_demo_checks_the_words_before_it_starts_the_graph(args, reason):
    result = subprocess.run(['bash', str(ROOT / 'scripts' / 'demo.sh'), *args], capture_output=True,
                            text=True, timeout=120, cwd=ROOT)
    assert result.returncode != 0
    assert reason in result.stderr
    assert 'starting the graph' not in result.stdout + result.stderr
