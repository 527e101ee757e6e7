/* The OpenVDB and OpenImageIO modules, opened on first use: see module.h. */
#define _GNU_SOURCE /* dladdr */
#include "module.h"

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The library functions the modules call, by the lists of sv_module_abi.h. */
static const sv_module_host host = {
#define SV_X_(ret, name, params, args) name,
  SV_MODULE_HOST_FUNCTIONS(SV_X_)
#undef SV_X_
};

typedef struct module_state {
  const char *file;
  pthread_once_t once;
  const void *api;             /* set once loaded */
  sv_status status;            /* of the load */
  char message[1024];          /* its message, for every later call */
} module_state;

static module_state modules[] = {
  {SV_MODULE_OPENVDB, PTHREAD_ONCE_INIT, NULL, SV_OK, ""},
  {SV_MODULE_OPENIMAGEIO, PTHREAD_ONCE_INIT, NULL, SV_OK, ""},
};

/* The directory of the object holding this function (executable or shared library), resolved;
 * "" if unknown. dladdr gives argv[0] for the executable, which may be a bare name found on
 * PATH or relative to another directory: then /proc/self/exe. */
static void own_dir(char *out, size_t cap)
{
  char buf[PATH_MAX];
  Dl_info info;
  out[0] = '\0';
  const int found = dladdr((const void *)&own_dir, &info) && info.dli_fname && strchr(info.dli_fname, '/');
  if (!(found && realpath(info.dli_fname, buf))) {
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0)
      return;
    buf[n] = '\0';
  }
  char *slash = strrchr(buf, '/');
  if (!slash)
    return;
  *slash = '\0';
  snprintf(out, cap, "%s", buf[0] ? buf : "/");
}

static void add_dir(sv_module_dirs *d, const char *dir, const char *suffix)
{
  if (d->n < SV_MODULE_MAX_DIRS && dir[0] &&
      (size_t)snprintf(d->dir[d->n], SV_MODULE_PATH_CAP, "%s%s", dir, suffix) < SV_MODULE_PATH_CAP)
    ++d->n;
}

void sv_module_search_dirs(sv_module_dirs *d)
{
  d->n = 0;
  const char *env = getenv("SUPERVOX_MODULE_DIR");
  if (env)
    add_dir(d, env, "");
  char own[SV_MODULE_PATH_CAP];
  own_dir(own, sizeof own);
  add_dir(d, own, "/supervox");
  add_dir(d, own, "/../lib/supervox");
  add_dir(d, SV_MODULE_INSTALL_DIR, "");
  add_dir(d, SV_MODULE_BUILD_DIR, "");
}

/* Appends "; text" to the list of paths tried (truncated when it is full). */
static void note(char *tried, size_t cap, const char *path, const char *why)
{
  const size_t used = strlen(tried);
  if (used + 1 < cap && snprintf(tried + used, cap - used, "%s%s: %s", used ? "; " : "", path, why) < 0)
    tried[used] = '\0';
}

/* One candidate: 1 with its table, else 0 and the reason in why. */
static int try_open(const char *path, const void **api, char *why, size_t cap)
{
  if (access(path, F_OK) != 0) {
    snprintf(why, cap, "absent");
    return 0;
  }
  void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char *e = dlerror();
    snprintf(why, cap, "%s", e ? e : "dlopen failed");
    return 0;
  }
  sv_module_entry_fn entry;
  *(void **)&entry = dlsym(h, SV_MODULE_ENTRY); /* POSIX's way from object to function pointer */
  if (!entry) {
    const char *e = dlerror();
    snprintf(why, cap, "no %s: %s", SV_MODULE_ENTRY, e ? e : "dlsym failed");
    dlclose(h);
    return 0;
  }
  const int abi = entry(SV_MODULE_ABI, &host, api);
  if (abi != SV_MODULE_ABI || !*api) {
    snprintf(why, cap, "module ABI %d, this supervox needs %d", abi, SV_MODULE_ABI);
    *api = NULL;
    dlclose(h);
    return 0;
  }
  return 1; /* never closed: OpenVDB and OpenImageIO do not unload cleanly */
}

sv_status sv_module_open(const char *file, const sv_module_dirs *dirs, const void **api)
{
  char tried[900] = "", path[SV_MODULE_PATH_CAP + 64], why[512];
  *api = NULL;
  for (int i = 0; i < dirs->n; ++i) {
    snprintf(path, sizeof path, "%s/%s", dirs->dir[i], file);
    if (try_open(path, api, why, sizeof why))
      return SV_OK;
    note(tried, sizeof tried, path, why);
  }
  return sv_error(SV_ERR_EXTERNAL, "cannot load the module %s (set SUPERVOX_MODULE_DIR to its directory); tried %s",
                  file, dirs->n ? tried : "no directory");
}

static void load(module_state *m)
{
  sv_module_dirs *dirs = malloc(sizeof *dirs);
  if (!dirs) {
    m->status = SV_ERR_NOMEM;
    snprintf(m->message, sizeof m->message, "out of memory loading the module %s", m->file);
    return;
  }
  sv_module_search_dirs(dirs);
  const void *api = NULL;
  m->status = sv_module_open(m->file, dirs, &api);
  free(dirs);
  if (m->status != SV_OK)
    snprintf(m->message, sizeof m->message, "%s", sv_last_error());
  else
    __atomic_store_n(&m->api, api, __ATOMIC_RELEASE);
}

static void load_vdb(void) { load(&modules[SV_MODULE_VDB]); }
static void load_oiio(void) { load(&modules[SV_MODULE_OIIO]); }

sv_status sv_module_get(sv_module_id id, const void **api)
{
  module_state *m = &modules[id];
  pthread_once(&m->once, id == SV_MODULE_VDB ? load_vdb : load_oiio);
  *api = m->api;
  if (m->status != SV_OK)
    return sv_error(m->status, "%s", m->message);
  return SV_OK;
}

const void *sv_module_loaded(sv_module_id id)
{
  return __atomic_load_n(&modules[id].api, __ATOMIC_ACQUIRE);
}
