#!/usr/bin/env python3
"""The layering of the modules (issue 14) and the library's surface.

  - tools/ includes only public headers (supervox/...) and its own folder's headers;
  - nothing in src/ or vdbwrap/ includes a header of tools/;
  - render, store and par do not include resample.h (par's distributed resampler excepted),
    nor do their public headers;
  - libsupervox.so exports exactly the functions declared in include/supervox/ (marked SV_API):
    every symbol it defines is one of them, and every one of them is there.

Usage: test_layering.py SOURCE_DIR LIBSUPERVOX_SO
"""
import glob
import os
import re
import subprocess
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def includes(path):
    with open(path, encoding="utf-8") as f:
        return INCLUDE.findall(f.read())


def sources(root, *dirs):
    for d in dirs:
        for ext in ("c", "h", "cpp"):
            yield from glob.glob(os.path.join(root, d, "**", "*." + ext), recursive=True)


def main():
    src, lib = sys.argv[1], sys.argv[2]
    bad = []
    for f in sources(src, "tools"):
        here = os.path.dirname(f)
        for inc in includes(f):
            if not inc.startswith("supervox/") and not os.path.exists(os.path.join(here, inc)):
                bad.append(f"{os.path.relpath(f, src)} includes a private header: {inc}")
    tool_headers = {os.path.basename(h) for h in sources(src, "tools") if h.endswith(".h")}
    for f in sources(src, "src", "vdbwrap"):
        for inc in includes(f):
            if inc.startswith("tools/") or (os.path.basename(inc) in tool_headers and not
                                             os.path.exists(os.path.join(src, "src", inc))):
                bad.append(f"{os.path.relpath(f, src)} includes a header of tools/: {inc}")
    # par's two files whose job is resampling over ranks (par_volume.c, par_gradient.c) call the
    # resampler; par.h and the rest of par see volumes only
    resamplers = {"par_volume.c", "par_gradient.c"}
    for mod in ("render", "store", "par", "composite"):
        for f in sources(src, os.path.join("src", mod)):
            if os.path.basename(f) in resamplers:
                continue
            if any(i.endswith("resample.h") or i.startswith("resample/") for i in includes(f)):
                bad.append(f"{os.path.relpath(f, src)} includes resample.h ({mod} must not)")
    for h in ("render.h", "store.h", "par.h", "composite.h", "volume.h"):
        if any(i.endswith("resample.h") for i in includes(os.path.join(src, "include", "supervox", h))):
            bad.append(f"include/supervox/{h} includes resample.h")

    # the declared API: every SV_API function of the public headers
    declared = set()
    for h in glob.glob(os.path.join(src, "include", "supervox", "*.h")):
        with open(h, encoding="utf-8") as f:
            text = f.read()
        declared |= set(re.findall(r"^SV_API\b[^;{]*?\b(sv_\w+)\s*\(", text, re.M))
    if len(declared) < 200:
        bad.append(f"only {len(declared)} SV_API functions found in include/supervox: the scan is broken")
    out = subprocess.run(["nm", "-D", "--defined-only", lib], capture_output=True, text=True, check=True).stdout
    exported = set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "TtWwDdBbRrVviu":
            exported.add(parts[2].split("@")[0])
    exported -= {"_init", "_fini", "_edata", "_end", "__bss_start"}
    # GCC's locks of named OpenMP critical sections are common symbols, visible by design
    exported = {e for e in exported if not e.startswith(".gomp_critical_user_")}
    extra = sorted(exported - declared)
    missing = sorted(declared - exported)
    if extra:
        bad.append(f"libsupervox.so exports {len(extra)} symbols no public header declares: {extra[:12]}")
    if missing:
        bad.append(f"libsupervox.so lacks {len(missing)} declared functions: {missing[:12]}")
    for b in bad:
        print("FAIL:", b)
    print(f"{len(declared)} public functions, {len(exported)} exported; {len(bad)} failures")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
