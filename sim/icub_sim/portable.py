"""The portable environment: the code paths that libraries otherwise pick by the CPU, pinned to
the x86-64-v2 level, so a recording, an evaluation or a report gives the same numbers on every
x86-64 machine. The libraries read these variables when they load, so they are set before the
process starts: `python -m icub_sim.dataset` starts itself again under them, and
scripts/reproduce.sh exports them (`eval "$(python -m icub_sim.portable)"`).

Measured on one machine: OpenBLAS's kernels alone, or glibc's libm variants alone, move a
recording's joints by up to 6e-5 rad; torch's vectorised kernels move evaluation figures in the
last bits.
"""
import os
import shlex
import sys

PORTABLE_ENV = {
    'OPENBLAS_CORETYPE': 'Nehalem',            # one set of BLAS/LAPACK kernels (numpy, scipy) on every CPU
    'OPENBLAS_NUM_THREADS': '1',               # and one summation order
    'NPY_DISABLE_CPU_FEATURES': 'X86_V3 X86_V4 AVX512_ICL AVX512_SPR',   # numpy's baseline loops
    'GLIBC_TUNABLES': 'glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-FMA4,-AVX512F',   # libm's SSE2 variants
    'ATEN_CPU_CAPABILITY': 'default',          # torch's unvectorised kernels
    'MKL_CBWR': 'COMPATIBLE',                  # MKL's conditional numerical reproducibility
}
PORTABLE_MARK = 'ICUB_PORTABLE'


def portable_environ(environ=os.environ) -> dict:
    """environ with PORTABLE_ENV (a user's own GLIBC_TUNABLES are kept after ours)."""
    env = dict(environ, **PORTABLE_ENV, **{PORTABLE_MARK: '1'})
    if environ.get('GLIBC_TUNABLES') and not environ['GLIBC_TUNABLES'].startswith(PORTABLE_ENV['GLIBC_TUNABLES']):
        env['GLIBC_TUNABLES'] = f"{PORTABLE_ENV['GLIBC_TUNABLES']}:{environ['GLIBC_TUNABLES']}"
    return env


def is_portable(environ=os.environ) -> bool:
    return all(environ.get(k, '').startswith(v) for k, v in PORTABLE_ENV.items())


def main(argv=None) -> int:
    """Print the portable environment as shell exports."""
    import argparse
    argparse.ArgumentParser(prog='python -m icub_sim.portable',
                            description='Print the portable environment as shell exports.').parse_args(argv)
    env = portable_environ()
    for key in (*PORTABLE_ENV, PORTABLE_MARK):
        print(f'export {key}={shlex.quote(env[key])}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
