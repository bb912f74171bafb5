"""PyBullet's EGL renderer plugin on Mesa's software OpenGL (llvmpipe), for the head camera.

The pybullet wheel ships `eglRenderer`, a plugin that draws getCameraImage with OpenGL
through a headless EGL context. Here there is no GPU, so Mesa's llvmpipe (Debian's
libegl1, libegl-mesa0 and libgl1-mesa-dri; scripts/setup.sh installs them) rasterises on the
CPU, with JIT-compiled SIMD shaders: a frame of the table view with the arm in it costs
about 0.7 of a TinyRenderer frame's CPU (36-39 against 50-55 ms), once its shadow map is off
(see disable_shadow_map).

Two things about the plugin decide how it is used:
- it draws only bodies created after it was loaded, so World.create loads it right after
  connecting, before the robot;
- once loaded it serves every getCameraImage of that client, whatever `renderer` says.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import pkgutil
import struct

PLUGIN_MODULE = 'eglRenderer'
PLUGIN_ENTRY = '_eglRendererPlugin'
APT_PACKAGES = 'libegl1 libegl-mesa0 libgl1-mesa-dri'
# GLInstancingRenderer.cpp keeps shadows on in a file-level global ("todo: make this
# configurable"); the plugin ignores getCameraImage's shadow=0. With it on, every frame
# first renders a 4096x4096 shadow map: on llvmpipe that makes a frame slower than the
# TinyRenderer's (measured 62-77 ms against 38-57 ms), and it casts shadows the
# TinyRenderer frames never had.
SHADOW_FLAG_SYMBOL = b'useShadowMap'
# llvmpipe rasterises with one thread per core unless LP_NUM_THREADS says otherwise. That
# default is kept: a frame costs no more CPU with 2 threads than with 1 (31.5-39.0 against
# 36.5-38.5 ms) and arrived sooner with 2 in three runs of four on the loaded machine.


class RendererUnavailable(RuntimeError):
    """The EGL renderer cannot run here (no libEGL, no plugin, or the plugin failed to load)."""


def plugin_path() -> str:
    loader = pkgutil.get_loader(PLUGIN_MODULE)
    if loader is None:
        raise RendererUnavailable(f'the pybullet wheel has no {PLUGIN_MODULE} plugin')
    return loader.get_filename()


def check_libraries() -> None:
    """Raise RendererUnavailable, naming the Debian packages, if EGL or Mesa is missing."""
    if ctypes.util.find_library('EGL') is None:
        raise RendererUnavailable(f'libEGL not found: install the Debian packages {APT_PACKAGES} '
                                  '(bash scripts/setup.sh does)')
    try:
        ctypes.CDLL('libEGL.so.1')
    except OSError as err:
        raise RendererUnavailable(f'libEGL.so.1 does not load ({err}): install {APT_PACKAGES}') from None


def load(client) -> int:
    """Load the plugin into a fresh client (before any body is created); its plugin id."""
    from .robot import quiet_stdio
    check_libraries()
    path = plugin_path()
    with quiet_stdio():  # the plugin prints its GL strings
        plugin = client.loadPlugin(path, PLUGIN_ENTRY)
    if plugin < 0:
        raise RendererUnavailable(f'{PLUGIN_MODULE} did not load (no EGL display?); '
                                  f'install {APT_PACKAGES}')
    disable_shadow_map(path)
    return plugin


def disable_shadow_map(path: str) -> None:
    """Turn the plugin's shadow pass off in this process (the flag is process-wide).

    The flag is a local data symbol, so it is found in the library's own symbol table and
    written where the library is mapped. A build without it raises RendererUnavailable.
    """
    offset = _symbol_offset(os.path.realpath(path), SHADOW_FLAG_SYMBOL)
    base = _load_base(os.path.realpath(path))
    if offset is None or base is None:
        raise RendererUnavailable(f'{path}: no {SHADOW_FLAG_SYMBOL.decode()} flag found; '
                                  'this pybullet build is not the pinned one')
    flag = ctypes.c_uint8.from_address(base + offset)
    if flag.value not in (0, 1):
        raise RendererUnavailable(f'{path}: {SHADOW_FLAG_SYMBOL.decode()} holds {flag.value}, not a bool')
    flag.value = 0


def _load_base(real_path: str) -> int | None:
    """Where the shared library's first page is mapped in this process."""
    with open('/proc/self/maps') as maps:
        for line in maps:
            fields = line.split()
            if len(fields) >= 6 and int(fields[2], 16) == 0 and os.path.realpath(fields[5]) == real_path:
                return int(fields[0].split('-')[0], 16)
    return None


@functools.lru_cache(maxsize=None)
def _symbol_offset(real_path: str, name: bytes) -> int | None:
    """st_value of a symbol in an ELF64 little-endian file's .symtab (None if absent)."""
    with open(real_path, 'rb') as elf:
        data = elf.read()
    if data[:4] != b'\x7fELF' or data[4] != 2 or data[5] != 1:
        return None
    shoff, = struct.unpack_from('<Q', data, 0x28)
    shentsize, shnum = struct.unpack_from('<HH', data, 0x3A)
    sections = [struct.unpack_from('<IIQQQQIIQQ', data, shoff + i * shentsize) for i in range(shnum)]
    for _name, kind, _flags, _addr, offset, size, link, _info, _align, entsize in sections:
        if kind != 2 or not entsize:  # SHT_SYMTAB
            continue
        strtab_offset = sections[link][4]
        for start in range(offset, offset + size, entsize):
            st_name, _st_info, _st_other, _st_shndx, st_value, _st_size = struct.unpack_from('<IBBHQQ', data, start)
            end = data.index(b'\0', strtab_offset + st_name)
            if data[strtab_offset + st_name:end] == name:
                return st_value
    return None
