/*
 * FMI 2.0 status shim of the CurvedBeamHopper FMU (linux64).
 *
 * Built by cbh_exu/fmu/build.py into binaries/linux64/CurvedBeamHopper.so; pythonfmu's own native
 * wrapper (pythonfmu 0.7.0) ships beside it as binaries/linux64/libpythonfmu-export.so and does all
 * the work. Every fmi2 function is forwarded to it; the shim only changes what a host sees:
 *
 * 1. Status. pythonfmu maps a Python do_step returning False to fmi2Discard (with "terminated"
 *    set: fmpy then ends the run quietly, as if the model had asked to stop) and every Python
 *    exception to fmi2Fatal; it has no way to return fmi2Error. The slave therefore reports a
 *    failed call by logging a message with status fmi2Error and returning normally; the shim
 *    returns the worst status logged by the slave during the call (fmi2Warning, fmi2Error), or
 *    pythonfmu's own status when that is worse.
 * 2. Messages. pythonfmu drops every log message unless the host switched debug logging on, so
 *    the reason for an error was invisible in a default host. The shim keeps pythonfmu's logging
 *    on and filters itself: warnings and errors always reach the host's logger (as the FMI
 *    Reference FMUs do); other messages only with logging on (and, when categories were given
 *    to fmi2SetDebugLogging, only those categories). A '%' in a message is doubled: the text is
 *    passed as the logger's format string.
 * 3. Fatal. After an fmi2Fatal from pythonfmu (a Python exception escaped the slave), pythonfmu
 *    has already released the instance's Python objects, and fmi2FreeInstance would release
 *    them a second time (a double free: segmentation fault or heap corruption, measured). The
 *    shim then refuses every further call with fmi2Fatal and, on fmi2FreeInstance, frees only
 *    its own record (the dead instance's few bytes are leaked rather than freed twice).
 *
 * 4. Exit. pythonfmu keeps its interpreter state in a static std::shared_ptr (pyState) and resets
 *    it from the library's ELF destructor (finalizePythonInterpreter). When the library is still
 *    loaded at process exit, exit() runs the shared_ptr's own destructor first (C++ statics are
 *    atexit handlers) and the ELF destructor after it, which then releases the freed control
 *    block again: a write into freed heap memory, seen as "corrupted double-linked list" or
 *    "free(): corrupted unsorted chunks" aborts after all results were out (valgrind:
 *    "Invalid read ... in finalizePythonInterpreter ... block free'd ... in
 *    __run_exit_handlers"). pythonfmu's first loaded copy is never unloaded (its C++ unique
 *    symbols pin it), so a Python host that ran the FMU always met this at exit. The shim
 *    calls finalizePythonInterpreter itself before the shared_ptr's destructor runs: from an
 *    exit handler registered after pythonfmu's library was loaded (handlers run in reverse
 *    order), and, when the host unloads the shim but pythonfmu's library stays loaded, right
 *    then (what pythonfmu itself does when its library is unloaded).
 *
 * 5. Resource location. FMI 2.0 passes fmi2Instantiate the resources folder as a URI (RFC 3986,
 *    file scheme: percent-encoded, "file:///path", "file:/path" or "file://localhost/path").
 *    pythonfmu 0.7 only replaces "%20" by a space and cuts "file://": under a folder whose name
 *    has a non-ASCII character or a '%' (fmpy's "file:///tmp/%C3%BCn%C3%AF/resources") it opens
 *    a path that does not exist, its findClass returns NULL without a Python error and it calls
 *    that NULL: the host dies (SIGSEGV) in fmi2Instantiate. The shim decodes the URI itself
 *    (resource_path) and hands pythonfmu "file://" + the decoded path, which pythonfmu turns back
 *    into that path; a decoded path that pythonfmu would still change (it contains "%20") or
 *    that Python cannot take as a str (not UTF-8) is passed as /proc/self/fd/N of the folder,
 *    opened for the instance's lifetime. A location that is not a local folder is refused with
 *    an fmi2Error message instead of a crash.
 *
 * Python can ask whether it runs behind this shim: cbh_fmi2_status_shim_version() (2).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- the FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} Callbacks; /* the layout of fmi2CallbackFunctions */

#define EXPORT __attribute__((visibility("default")))
#define INNER_NAME "libpythonfmu-export.so"

/* ---- pythonfmu's library -------------------------------------------------------------------- */
#define FMI2_FUNCTIONS(X) \
    X(fmi2Component, Instantiate, (fmi2String, fmi2Type, fmi2String, fmi2String, \
                                   const Callbacks *, fmi2Boolean, fmi2Boolean)) \
    X(void, FreeInstance, (fmi2Component)) \
    X(fmi2Status, SetupExperiment, (fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, \
                                    fmi2Real)) \
    X(fmi2Status, EnterInitializationMode, (fmi2Component)) \
    X(fmi2Status, ExitInitializationMode, (fmi2Component)) \
    X(fmi2Status, Terminate, (fmi2Component)) \
    X(fmi2Status, Reset, (fmi2Component)) \
    X(fmi2Status, GetReal, (fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *)) \
    X(fmi2Status, GetInteger, (fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *)) \
    X(fmi2Status, GetBoolean, (fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *)) \
    X(fmi2Status, GetString, (fmi2Component, const fmi2ValueReference *, size_t, fmi2String *)) \
    X(fmi2Status, SetReal, (fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *)) \
    X(fmi2Status, SetInteger, (fmi2Component, const fmi2ValueReference *, size_t, \
                               const fmi2Integer *)) \
    X(fmi2Status, SetBoolean, (fmi2Component, const fmi2ValueReference *, size_t, \
                               const fmi2Boolean *)) \
    X(fmi2Status, SetString, (fmi2Component, const fmi2ValueReference *, size_t, \
                              const fmi2String *)) \
    X(fmi2Status, GetFMUstate, (fmi2Component, fmi2FMUstate *)) \
    X(fmi2Status, SetFMUstate, (fmi2Component, fmi2FMUstate)) \
    X(fmi2Status, FreeFMUstate, (fmi2Component, fmi2FMUstate *)) \
    X(fmi2Status, SerializedFMUstateSize, (fmi2Component, fmi2FMUstate, size_t *)) \
    X(fmi2Status, SerializeFMUstate, (fmi2Component, fmi2FMUstate, fmi2Byte *, size_t)) \
    X(fmi2Status, DeSerializeFMUstate, (fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *)) \
    X(fmi2Status, GetDirectionalDerivative, (fmi2Component, const fmi2ValueReference *, size_t, \
                                             const fmi2ValueReference *, size_t, \
                                             const fmi2Real *, fmi2Real *)) \
    X(fmi2Status, SetRealInputDerivatives, (fmi2Component, const fmi2ValueReference *, size_t, \
                                            const fmi2Integer *, const fmi2Real *)) \
    X(fmi2Status, GetRealOutputDerivatives, (fmi2Component, const fmi2ValueReference *, size_t, \
                                             const fmi2Integer *, fmi2Real *)) \
    X(fmi2Status, DoStep, (fmi2Component, fmi2Real, fmi2Real, fmi2Boolean)) \
    X(fmi2Status, CancelStep, (fmi2Component)) \
    X(fmi2Status, GetStatus, (fmi2Component, const fmi2StatusKind, fmi2Status *)) \
    X(fmi2Status, GetRealStatus, (fmi2Component, const fmi2StatusKind, fmi2Real *)) \
    X(fmi2Status, GetIntegerStatus, (fmi2Component, const fmi2StatusKind, fmi2Integer *)) \
    X(fmi2Status, GetBooleanStatus, (fmi2Component, const fmi2StatusKind, fmi2Boolean *)) \
    X(fmi2Status, GetStringStatus, (fmi2Component, const fmi2StatusKind, fmi2String *))

#define DECLARE_POINTER(ret, name, args) ret(*name) args;
static struct {
    void *handle;
    void (*finalize)(void); /* pythonfmu's finalizePythonInterpreter */
    char path[4096];
    char error[4096 + 256];
    FMI2_FUNCTIONS(DECLARE_POINTER)
} inner;
static pthread_once_t inner_once = PTHREAD_ONCE_INIT;
static int exit_handler_ran, destructor_ran;

static void at_exit_or_unload(void) {
    /* At process exit this runs before pythonfmu's static destructors (it was registered after
     * them); when the host unloads the shim it runs after unload_inner (see there). */
    exit_handler_ran = 1;
    if (!destructor_ran && inner.handle && inner.finalize) inner.finalize();
}

static void load_inner(void) {
    Dl_info info;
    char path[4096];
    if (!dladdr((void *)&load_inner, &info) || !info.dli_fname) {
        snprintf(inner.error, sizeof inner.error, "status shim: cannot find its own file");
        return;
    }
    const char *slash = strrchr(info.dli_fname, '/');
    size_t dir = slash ? (size_t)(slash - info.dli_fname) + 1 : 0;
    if (dir + sizeof INNER_NAME > sizeof path) {
        snprintf(inner.error, sizeof inner.error, "status shim: path too long");
        return;
    }
    memcpy(path, info.dli_fname, dir);
    memcpy(path + dir, INNER_NAME, sizeof INNER_NAME);
    memcpy(inner.path, path, sizeof path);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        snprintf(inner.error, sizeof inner.error, "status shim: cannot load %s: %s", path,
                 dlerror());
        return;
    }
#define LOAD_POINTER(ret, name, args) \
    *(void **)(&inner.name) = dlsym(handle, "fmi2" #name); \
    if (!inner.name) { \
        snprintf(inner.error, sizeof inner.error, "status shim: %s has no fmi2" #name, path); \
        dlclose(handle); \
        return; \
    }
    FMI2_FUNCTIONS(LOAD_POINTER)
    *(void **)(&inner.finalize) = dlsym(handle, "finalizePythonInterpreter");
    inner.handle = handle;
    atexit(at_exit_or_unload);
}

__attribute__((destructor)) static void unload_inner(void) {
    destructor_ran = 1;
    if (exit_handler_ran || !inner.handle) return; /* process exit: done by at_exit_or_unload */
    /* The host unloads the shim: unload pythonfmu's library as it would have been without the
     * shim. If it stays loaded (pinned), reset its state now, as its own unloading would. */
    dlclose(inner.handle);
    inner.handle = NULL;
    void *still = dlopen(inner.path, RTLD_NOW | RTLD_NOLOAD);
    if (still) {
        void (*finalize)(void);
        *(void **)(&finalize) = dlsym(still, "finalizePythonInterpreter");
        if (finalize) finalize();
        dlclose(still);
    }
}

/* ---- one instance --------------------------------------------------------------------------- */
typedef struct {
    fmi2Component inner;  /* pythonfmu's instance */
    Callbacks host;       /* the host's callbacks */
    Callbacks mine;       /* given to pythonfmu: its messages come to log_message */
    char *name;
    int logging_on;
    char **categories;
    size_t n_categories;
    fmi2Status worst;     /* worst status of a message logged during the current call */
    int dead;             /* pythonfmu returned fmi2Fatal: its Python objects are gone */
    int resources_fd;     /* the resources folder as /proc/self/fd/N (see resource_path), or -1 */
} Shim;

static int wanted(const Shim *s, fmi2Status status, fmi2String category) {
    if (status >= fmi2Warning) return 1;
    if (!s->logging_on) return 0;
    if (s->n_categories == 0) return 1;
    for (size_t i = 0; i < s->n_categories; i++)
        if (category && strcmp(category, s->categories[i]) == 0) return 1;
    return 0;
}

/* Log `message` through the host's logger as one line: the logger takes a printf format (FMI
 * 2.0), and hosts that print it unformatted (fmpy) must not see a lone "%s", so '%' is doubled and
 * the text is the format itself; line breaks (pythonfmu puts one after "Fatal py exception
 * encountered: [initialize] PyObject_Call") become spaces. */
static void log_text(const Callbacks *host, fmi2String name, fmi2Status status,
                     fmi2String category, fmi2String message) {
    if (!host->logger) return;
    size_t n = strlen(message), extra = 0, breaks = 0;
    for (size_t i = 0; i < n; i++) {
        extra += message[i] == '%';
        breaks += message[i] == '\n' || message[i] == '\r';
    }
    if (!extra && !breaks) {
        host->logger(host->componentEnvironment, name, status, category, message);
        return;
    }
    char *text = malloc(n + extra + 1);
    if (!text) return;
    char *p = text;
    for (size_t i = 0; i < n; i++) {
        char c = message[i];
        if (c == '\n' || c == '\r') {
            if (p > text && p[-1] != ' ' && i + 1 < n) *p++ = ' ';
            continue;
        }
        *p++ = c;
        if (c == '%') *p++ = '%';
    }
    *p = 0;
    host->logger(host->componentEnvironment, name, status, category, text);
    free(text);
}

static void forward(const Shim *s, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message) {
    log_text(&s->host, name, status, category, message);
}

static void log_message(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (!s || !message) return;
    if (status != fmi2Discard && status != fmi2Pending && status > s->worst) s->worst = status;
    if (wanted(s, status, category)) forward(s, name, status, category, message);
}

static void shim_error(Shim *s, fmi2Status status, const char *message) {
    forward(s, s->name, status, status == fmi2Fatal ? "logStatusFatal" : "logStatusError",
            message);
}

static fmi2Status finish(Shim *s, fmi2Status r) {
    if (r == fmi2Fatal) s->dead = 1;
    if (s->worst > r) r = s->worst;
    return r;
}

#define BEGIN(c) \
    Shim *s = (Shim *)(c); \
    if (!s) return fmi2Error; \
    if (s->dead) { \
        shim_error(s, fmi2Fatal, "this instance failed fatally before; only fmi2FreeInstance" \
                                 " is possible"); \
        return fmi2Fatal; \
    } \
    s->worst = fmi2OK;

/* ---- the FMI 2.0 API ------------------------------------------------------------------------ */
EXPORT int cbh_fmi2_status_shim_version(void) { return 2; }

static int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Whether the n bytes at s are valid UTF-8 (what Python's PyUnicode_FromString accepts). */
static int is_utf8(const unsigned char *s, size_t n) {
    size_t i = 0;
    while (i < n) {
        unsigned char c = s[i];
        size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
        if (!len || i + len > n || (len == 2 && c < 0xC2)) return 0;
        for (size_t k = 1; k < len; k++)
            if ((s[i + k] & 0xC0) != 0x80) return 0;
        if (len == 3 && ((c == 0xE0 && s[i + 1] < 0xA0) || (c == 0xED && s[i + 1] >= 0xA0))) return 0;
        if (len == 4 && ((c == 0xF0 && s[i + 1] < 0x90) || c > 0xF4 || (c == 0xF4 && s[i + 1] >= 0x90)))
            return 0;
        i += len;
    }
    return 1;
}

/* The local path of an FMI 2.0 resource location (a file URI: "file:///p", "file:/p",
 * "file://localhost/p", percent-encoded; a location without a scheme is taken as a path as it
 * is). Returns a malloc'ed path, or NULL with *why set. */
static char *resource_path(const char *location, const char **why) {
    static char reason[512];
    if (!location || !*location) {
        *why = "no resource location given";
        return NULL;
    }
    const char *p = location;
    int uri = 0;
    if (strncasecmp(p, "file:", 5) == 0) {
        uri = 1;
        p += 5;
        if (p[0] == '/' && p[1] == '/') { /* an authority: empty or localhost */
            const char *host = p + 2, *end = strchr(host, '/');
            size_t n = end ? (size_t)(end - host) : strlen(host);
            if (n != 0 && !(n == 9 && strncasecmp(host, "localhost", 9) == 0)) {
                snprintf(reason, sizeof reason, "the resource location %.300s names the host"
                         " '%.*s': only local folders (file:///path) can be loaded", location,
                         (int)(n < 100 ? n : 100), host);
                *why = reason;
                return NULL;
            }
            p = host + n;
        }
    } else if (strstr(p, "://")) {
        snprintf(reason, sizeof reason, "the resource location %.300s is not a file URI",
                 location);
        *why = reason;
        return NULL;
    }
    if (p[0] != '/') {
        snprintf(reason, sizeof reason, "the resource location %.300s is not an absolute path",
                 location);
        *why = reason;
        return NULL;
    }
    size_t n = strlen(p);
    char *out = malloc(n + 1), *o = out;
    if (!out) {
        *why = "out of memory";
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        if (uri && p[i] == '%') {
            int hi = hex_value(p[i + 1]); /* the string ends in NUL: no overread */
            int lo = hi >= 0 ? hex_value(p[i + 2]) : -1;
            if (hi < 0 || lo < 0 || (hi == 0 && lo == 0)) {
                snprintf(reason, sizeof reason, "the resource location %.300s has a malformed"
                         " percent-encoding at '%.3s'", location, p + i);
                *why = reason;
                free(out);
                return NULL;
            }
            *o++ = (char)(hi * 16 + lo);
            i += 2;
        } else if (uri && (p[i] == '?' || p[i] == '#')) {
            break; /* a query or fragment is not part of the path */
        } else {
            *o++ = p[i];
        }
    }
    *o = 0;
    return out;
}

/* The resource location to hand pythonfmu for the decoded folder `path`: "file://" + path, which
 * pythonfmu turns back into path, or /proc/self/fd/N when pythonfmu or Python would change or
 * refuse the path (*fd is then the descriptor, else -1). NULL with *why when the folder cannot be
 * opened. */
static char *location_for_pythonfmu(const char *path, int *fd, const char **why) {
    static char reason[512];
    *fd = -1;
    int plain = !strstr(path, "%20") && is_utf8((const unsigned char *)path, strlen(path));
    char *out;
    if (plain) {
        out = malloc(strlen(path) + 8);
        if (!out) {
            *why = "out of memory";
            return NULL;
        }
        strcpy(out, "file://");
        strcat(out, path);
        return out;
    }
    *fd = open(path, O_PATH | O_DIRECTORY | O_CLOEXEC);
    if (*fd < 0) {
        snprintf(reason, sizeof reason, "cannot open the resources folder %.300s: %s", path,
                 strerror(errno));
        *why = reason;
        return NULL;
    }
    out = malloc(64);
    if (!out) {
        close(*fd);
        *fd = -1;
        *why = "out of memory";
        return NULL;
    }
    snprintf(out, 64, "file:///proc/self/fd/%d", *fd);
    return out;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resources, const Callbacks *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->logger) return NULL;
    pthread_once(&inner_once, load_inner);
    if (!inner.handle) {
        log_text(functions, instanceName, fmi2Fatal, "logStatusFatal", inner.error);
        return NULL;
    }
    const char *why = NULL;
    char *path = resource_path(resources, &why);
    int fd = -1;
    char *location = path ? location_for_pythonfmu(path, &fd, &why) : NULL;
    free(path);
    if (!location) {
        log_text(functions, instanceName, fmi2Error, "logStatusError", why);
        return NULL;
    }
    Shim *s = calloc(1, sizeof *s);
    if (!s) {
        free(location);
        if (fd >= 0) close(fd);
        return NULL;
    }
    s->resources_fd = fd;
    s->host = *functions;
    s->mine = *functions;
    s->mine.logger = log_message;
    s->mine.stepFinished = NULL;
    s->mine.componentEnvironment = s;
    s->name = strdup(instanceName ? instanceName : "");
    s->logging_on = loggingOn == fmi2True;
    s->inner = inner.Instantiate(instanceName, fmuType, guid, location, &s->mine, visible,
                                 fmi2True);
    free(location);
    if (!s->inner) {
        if (s->resources_fd >= 0) close(s->resources_fd);
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

static void free_categories(Shim *s) {
    for (size_t i = 0; i < s->n_categories; i++) free(s->categories[i]);
    free(s->categories);
    s->categories = NULL;
    s->n_categories = 0;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Shim *s = (Shim *)c;
    if (!s) return;
    if (!s->dead) inner.FreeInstance(s->inner);
    if (s->resources_fd >= 0) close(s->resources_fd);
    free_categories(s);
    free(s->name);
    free(s);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                      const fmi2String categories[]) {
    Shim *s = (Shim *)c;
    if (!s) return fmi2Error;
    free_categories(s);
    s->logging_on = loggingOn == fmi2True;
    if (n > 0 && categories) {
        s->categories = calloc(n, sizeof *s->categories);
        if (!s->categories) return fmi2Error;
        for (size_t i = 0; i < n; i++)
            s->categories[s->n_categories++] = strdup(categories[i] ? categories[i] : "");
    }
    return fmi2OK;
}

#define FORWARD(c, call) \
    BEGIN(c) \
    return finish(s, inner.call);

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FORWARD(c, SetupExperiment(s->inner, toleranceDefined, tolerance, startTime, stopTimeDefined,
                               stopTime))
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FORWARD(c, EnterInitializationMode(s->inner))
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    FORWARD(c, ExitInitializationMode(s->inner))
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(c, Terminate(s->inner)) }

EXPORT fmi2Status fmi2Reset(fmi2Component c) { FORWARD(c, Reset(s->inner)) }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]) {
    FORWARD(c, GetReal(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Integer value[]) {
    FORWARD(c, GetInteger(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Boolean value[]) {
    FORWARD(c, GetBoolean(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[]) {
    FORWARD(c, GetString(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2Real value[]) {
    FORWARD(c, SetReal(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Integer value[]) {
    FORWARD(c, SetInteger(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Boolean value[]) {
    FORWARD(c, SetBoolean(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[]) {
    FORWARD(c, SetString(s->inner, vr, nvr, value))
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    FORWARD(c, GetFMUstate(s->inner, state))
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    FORWARD(c, SetFMUstate(s->inner, state))
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    FORWARD(c, FreeFMUstate(s->inner, state))
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    FORWARD(c, SerializedFMUstateSize(s->inner, state, size))
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                        size_t size) {
    FORWARD(c, SerializeFMUstate(s->inner, state, bytes, size))
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    FORWARD(c, DeSerializeFMUstate(s->inner, bytes, size, state))
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                               const fmi2ValueReference vUnknown[], size_t nU,
                                               const fmi2ValueReference vKnown[], size_t nK,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    FORWARD(c, GetDirectionalDerivative(s->inner, vUnknown, nU, vKnown, nK, dvKnown, dvUnknown))
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t nvr, const fmi2Integer order[],
                                              const fmi2Real value[]) {
    FORWARD(c, SetRealInputDerivatives(s->inner, vr, nvr, order, value))
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               fmi2Real value[]) {
    FORWARD(c, GetRealOutputDerivatives(s->inner, vr, nvr, order, value))
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    FORWARD(c, DoStep(s->inner, t, h, noSetPrior))
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD(c, CancelStep(s->inner)) }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    FORWARD(c, GetStatus(s->inner, kind, value))
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    FORWARD(c, GetRealStatus(s->inner, kind, value))
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind,
                                       fmi2Integer *value) {
    FORWARD(c, GetIntegerStatus(s->inner, kind, value))
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind,
                                       fmi2Boolean *value) {
    FORWARD(c, GetBooleanStatus(s->inner, kind, value))
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind,
                                      fmi2String *value) {
    FORWARD(c, GetStringStatus(s->inner, kind, value))
}
