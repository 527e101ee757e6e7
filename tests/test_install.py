"""The installed supervox, as a user gets it: `cmake --install` into a temporary prefix, then
the consumer in tests/consumers (copied out of the tree) built against that prefix only, with
its CMake package (shared and static) and with pkg-config (shared and static). Each build renders
a hybrid mesh made in memory and writes it as a .vtu; the installed `supervox render` of that
.vtu with the options the consumer's comment gives must draw the same picture (largest channel
difference at most 1/255), and not a black one. Every public header must compile on its own.

Usage: test_install.py CMAKE BUILD_DIR CONSUMER_DIR SOURCE_DIR VERSION
Exit 77 (skip) only when a C compiler or pkg-config is missing.
"""
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

cmake, build, consumers, source, version = sys.argv[1:6]
failures = []


def run(cmd, cwd=None, env=None, timeout=300):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError("%s failed (%d):\n%s%s" % (" ".join(cmd), r.returncode, r.stdout, r.stderr))
    return r.stdout


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


cc = shutil.which("cc")
pkg_config = shutil.which("pkg-config")
if not cc or not pkg_config:
    print("skipped: no %s" % ("cc" if not cc else "pkg-config"))
    sys.exit(77)
cxx = shutil.which("c++")
generator = ["-G", "Ninja"] if shutil.which("ninja") else []

work = tempfile.mkdtemp(prefix="supervox_install_")
prefix = os.path.join(work, "prefix")
run([cmake, "--install", build, "--prefix", prefix])
lib = os.path.join(prefix, "lib")

# ---- what is installed ----
headers = sorted(os.path.basename(h) for h in glob.glob(os.path.join(source, "include", "supervox", "*.h")))
installed = sorted(os.path.basename(h) for h in glob.glob(os.path.join(prefix, "include", "supervox", "*.h")))
check(headers and headers == installed, "headers installed: %s, in the tree: %s" % (installed, headers))
docs = sorted(os.listdir(os.path.join(source, "docs")))
check(os.path.isdir(os.path.join(prefix, "share", "doc", "supervox")) and
      all(os.path.exists(os.path.join(prefix, "share", "doc", "supervox", d)) for d in docs), "docs under share/doc/supervox")
so = os.path.join(lib, "libsupervox.so")
check(os.path.realpath(so) == os.path.join(lib, "libsupervox.so." + version), "libsupervox.so -> libsupervox.so." + version)
check(os.access(os.path.join(prefix, "bin", "supervox"), os.X_OK), "bin/supervox")
for f in ["cmake/supervox/supervoxConfig.cmake", "cmake/supervox/supervoxConfigVersion.cmake", "pkgconfig/supervox.pc"]:
    check(os.path.exists(os.path.join(lib, f)), "lib/" + f)
members = run(["ar", "t", os.path.join(lib, "libsupervox.a")]).split() if shutil.which("ar") else []
check(not members or ("status.c.o" in members and "module.c.o" in members),
      "libsupervox.a holds sv_core's and sv_vdbwrap's objects too")
for m in ["sv_openvdb.so", "sv_openimageio.so"]:  # opened on first use, found beside the library
    check(os.path.exists(os.path.join(lib, "supervox", m)), "lib/supervox/" + m)

env = dict(os.environ, PKG_CONFIG_PATH=os.path.join(lib, "pkgconfig"))
cflags = run([pkg_config, "--cflags", "supervox"], env=env).split()
libs = run([pkg_config, "--libs", "supervox"], env=env).split()
static_libs = ["-l:libsupervox.a" if x == "-lsupervox" else x
               for x in run([pkg_config, "--static", "--libs", "supervox"], env=env).split()]

# ---- each public header on its own, with nothing but the prefix (and MPI) ----
for h in installed:
    probe = os.path.join(work, "header.c")
    with open(probe, "w") as f:
        f.write('#include "supervox/%s"\n#include "supervox/%s"\n' % (h, h))
    for compiler, std in [(cc, "-std=c17"), (cxx, "-std=c++17")]:
        if not compiler:
            continue
        # Open MPI's deprecated C++ bindings, which <mpi.h> pulls into C++, warn on their own
        lang = ["-x", "c++", "-DOMPI_SKIP_MPICXX", "-DMPICH_SKIP_MPICXX"] if compiler == cxx else []
        try:
            run([compiler] + lang + [std, "-Wall", "-Wextra", "-Werror", "-fsyntax-only"] + cflags + [probe])
        except RuntimeError as e:
            check(False, "%s alone (%s): %s" % (h, os.path.basename(compiler), e))

# ---- and all of them through the CMake target (its include directories carry MPI's) ----
hdir = os.path.join(work, "cmake_headers")
os.makedirs(hdir)
with open(os.path.join(hdir, "headers.c"), "w") as f:
    f.write("".join('#include "supervox/%s"\n' % h for h in installed) + "int main(void) { return 0; }\n")
with open(os.path.join(hdir, "CMakeLists.txt"), "w") as f:
    f.write("cmake_minimum_required(VERSION 3.20)\nproject(headers C)\nfind_package(supervox 0.1 REQUIRED)\n"
            "add_executable(headers headers.c)\ntarget_link_libraries(headers PRIVATE supervox::supervox)\n")
try:
    run([cmake, "-S", hdir, "-B", os.path.join(hdir, "build"), "-DCMAKE_PREFIX_PATH=" + prefix] + generator)
    run([cmake, "--build", os.path.join(hdir, "build")])
except RuntimeError as e:
    check(False, "every header through supervox::supervox: %s" % e)

# ---- the consumer, four ways ----
def copy_consumer(name):
    d = os.path.join(work, name)
    shutil.copytree(consumers, d)
    return d


outputs = {}
try:
    for kind in ["shared", "static"]:
        d = copy_consumer("cmake_" + kind)
        run([cmake, "-S", d, "-B", os.path.join(d, "build"), "-DCMAKE_PREFIX_PATH=" + prefix,
             "-DCMAKE_BUILD_TYPE=Release", "-DHYBRID_STATIC=" + ("ON" if kind == "static" else "OFF")] + generator)
        run([cmake, "--build", os.path.join(d, "build")])
        outputs["cmake_" + kind] = (os.path.join(d, "build", "hybrid_render"), d)
    d = copy_consumer("pkgconfig_shared")
    exe = os.path.join(d, "hybrid_render")
    run([cc, "-std=c17", "-Wall", "-Wextra", "-Werror", os.path.join(d, "hybrid_render.c"), "-o", exe] + cflags + libs + ["-lm"])
    outputs["pkgconfig_shared"] = (exe, d)
    d = copy_consumer("pkgconfig_static")
    exe = os.path.join(d, "hybrid_render")
    run([cc, "-std=c17", os.path.join(d, "hybrid_render.c"), "-o", exe] + cflags + static_libs + ["-lm"])
    outputs["pkgconfig_static"] = (exe, d)
except RuntimeError as e:
    check(False, "building a consumer: %s" % e)

pictures = {}
for name, (exe, d) in outputs.items():
    # the shared builds find libsupervox.so through CMake's rpath, or LD_LIBRARY_PATH
    run_env = dict(os.environ, LD_LIBRARY_PATH=lib) if name == "pkgconfig_shared" else dict(os.environ)
    png, vtu = os.path.join(d, "hybrid.png"), os.path.join(d, "hybrid.vtu")
    try:
        out = run([exe, png, vtu], cwd=d, env=run_env)
    except RuntimeError as e:
        check(False, "%s: %s" % (name, e))
        continue
    print(name + ":", out.strip().replace("\n", "; "))
    check("cells used 15, degenerate 0, inverted 0" in out, "%s: every cell used, none inverted: %s" % (name, out))
    pictures[name] = (png, vtu)
check(len(pictures) == 4, "four consumers ran")

# ---- the installed command on the consumer's .vtu, with the options of its comment ----
with open(os.path.join(consumers, "hybrid_render.c")) as f:
    m = re.search(r"\*\s+supervox render hybrid\.vtu (.*?)-o cli\.png", f.read(), re.S)
options = m.group(1).replace("*", " ").split() if m else []
check("--field" in options and "--no-store" in options, "the consumer's comment gives the command: %s" % options)
supervox = os.path.join(prefix, "bin", "supervox")


def compare(a, b):
    return json.loads(run([supervox, "compare", a, b, "--json"]))["max"]


if pictures and options:
    png, vtu = pictures[sorted(pictures)[0]]
    cli = os.path.join(work, "cli.png")
    print(run([supervox, "render", vtu] + options + ["-o", cli]).strip())
    black = os.path.join(work, "black.ppm")
    with open(black, "wb") as f:
        f.write(b"P6 200 120 255\n" + bytes(3 * 200 * 120))
    lit = compare(cli, black)
    check(lit > 0.3, "the command's picture is not black (brightest channel %g)" % lit)
    for name, (png, _) in sorted(pictures.items()):
        d = compare(png, cli)
        print("%-17s against supervox render: max difference %g" % (name, d))
        check(d <= 1 / 255 + 1e-6, "%s: max difference %g > 1/255" % (name, d))

# ---- the Fortran module: through the CMake package, and by hand with mpif90 ----
fortran = os.path.join(consumers, "fortran")
mpif90 = shutil.which("mpif90")
gfortran = shutil.which("gfortran")
check(not gfortran or os.path.exists(os.path.join(prefix, "include", "supervox", "fortran", "supervox_insitu.mod")),
      "include/supervox/fortran/supervox_insitu.mod")
fortran_runs = {}
try:
    if not gfortran:
        raise StopIteration  # no Fortran compiler: supervox built no module
    d = os.path.join(work, "fortran_cmake")
    shutil.copytree(fortran, d)
    run([cmake, "-S", d, "-B", os.path.join(d, "build"), "-DCMAKE_PREFIX_PATH=" + prefix] + generator)
    run([cmake, "--build", os.path.join(d, "build")])
    fortran_runs["fortran_cmake"] = (os.path.join(d, "build", "insitu_box"), d)
    if mpif90:
        d = os.path.join(work, "fortran_mpif90")
        shutil.copytree(fortran, d)
        exe = os.path.join(d, "insitu_box")
        run([mpif90, "-I" + os.path.join(prefix, "include", "supervox", "fortran"), os.path.join(d, "insitu_box.f90"), "-o", exe,
             "-L" + lib, "-lsupervox_fortran", "-lsupervox", "-Wl,-rpath," + lib])
        fortran_runs["fortran_mpif90"] = (exe, d)
except StopIteration:
    print("the Fortran module left out: no gfortran")
except RuntimeError as e:
    check(False, "building the Fortran consumer: %s" % e)
supervox = os.path.join(prefix, "bin", "supervox")
picture_options = {"size": [96, 80], "range": [0, 6], "opacity": "0:0.2,6:0.9", "azimuth": 40}
for name, (exe, d) in sorted(fortran_runs.items()):
    with open(os.path.join(d, "vis.json"), "w") as f:
        json.dump({"datasets": [{"field": "f", "resolution": 24, "images": [dict(picture_options, output="box.png")]}]}, f)
    try:
        out = run([exe, os.path.join(d, "vis.json"), os.path.join(d, "box.vtu")], cwd=d)
    except RuntimeError as e:
        check(False, "%s: %s" % (name, e))
        continue
    check("bad field: status" in out and "components" in out and "status 0" not in out,
          "%s: a bad call returns its status and message: %s" % (name, out.strip()))
    check("section: status 1" in out and "not contiguous" in out,
          "%s: a section that is not contiguous is refused: %s" % (name, out.strip()))
    check("short offsets: status 1" in out and "offsets for" in out,
          "%s: offsets of the wrong size are refused: %s" % (name, out.strip()))
    check("execute after them: status 1" in out and "components" in out,
          "%s: the next execute returns the first failure: %s" % (name, out.strip()))
    post = os.path.join(d, "post.png")
    run([supervox, "render", os.path.join(d, "box.vtu"), "--field", "f", "--size", "96x80", "--range", "0,6",
         "--opacity", "0:0.2,6:0.9", "--azimuth", "40", "--resolution", "24", "--no-store", "-o", post])
    diff = json.loads(run([supervox, "compare", os.path.join(d, "box_t0007.png"), post, "--json"]))["max"]
    print("%s: in situ against supervox render of its .vtu: max difference %g" % (name, diff))
    check(diff <= 1 / 255 + 1e-6, "%s: in situ image differs from post hoc by %g > 1/255" % (name, diff))
check(not gfortran or len(fortran_runs) == (2 if mpif90 else 1), "the Fortran consumers ran: %s" % sorted(fortran_runs))

if failures:
    print("%d failure(s); files kept in %s" % (len(failures), work))
    sys.exit(1)
shutil.rmtree(work)
print("ok")
