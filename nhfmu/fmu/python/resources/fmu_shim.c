/* The binary of nhfmu's FMUs: the FMI 2.0 co-simulation functions in C, each calling the Python
 * slave (a pythonfmu Fmi2Slave subclass, nhfmu.fmu.python.slave.ModelSlave) through the Python C API.
 * It replaces pythonfmu's C++ binary, whose faults show in real hosts: it re-runs the slave script
 * and leaks a few kB and a sys.path entry per instantiate, leaks every log message, cannot be
 * unloaded (STB_GNU_UNIQUE symbols), and starts the interpreter on a thread of its own that runs
 * Py_Finalize from the exit handlers, which with scipy loaded reads freed memory and crashes the
 * host after correct results.
 *
 * 1. Loading: no Python symbol is linked; every one is looked up with dlsym. When the process has
 *    no libpython (a C host without LD_PRELOAD), the constructor dlopen()s the building
 *    machine's with RTLD_GLOBAL, so numpy's extension modules resolve against it later.
 * 2. The interpreter: when none runs at fmi2Instantiate (a C host, with or without a preloaded
 *    libpython), this layer starts it, with the building interpreter's prefix as its home unless
 *    PYTHONHOME says otherwise, and never finalizes it (embedded numpy cannot be finalized and
 *    started again). A preloaded libpython of another minor version is refused with a message.
 *    In a Python host (fmpy) the process's own interpreter is used and nothing is loaded or set.
 * 3. Instances: fmi2Instantiate puts the FMU's resources folder on sys.path for one call of
 *    nhfmu_bootstrap.instantiate (which checks the Python, imports the slave module once per
 *    process and makes the instance) and takes it off again.
 * 4. Statuses: the slave does not raise on bad input; it logs an Error and returns. This layer
 *    returns the worst status logged during a call (an invalid parameter gives fmi2Error and the
 *    instance lives on), a False from do_step as fmi2Discard, and a Python exception (a bug) as
 *    fmi2Fatal with the exception in one log line. It answers fmi2GetBooleanStatus(fmi2Terminated)
 *    and fmi2GetRealStatus(fmi2LastSuccessfulTime), so a master knows when to stop after a
 *    discarded step (a message of category "logTerminate" marks the FMU as terminated).
 *
 * Compiled by nhfmu.fmu.python.fmus at build time:
 *   gcc -shared -fPIC -O2 -DNHFMU_LIBPYTHON=... -DNHFMU_PYTHONHOME=... -DNHFMU_PYTHON_VERSION=...
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef NHFMU_LIBPYTHON
#define NHFMU_LIBPYTHON "libpython3.so"
#endif
#ifndef NHFMU_PYTHONHOME
#define NHFMU_PYTHONHOME ""
#endif
#ifndef NHFMU_PYTHON_VERSION
#define NHFMU_PYTHON_VERSION ""  /* "3.11": the minor version the FMU was built with */
#endif

static void* own_python = NULL;  /* libpython when this layer loaded it (non-Python host) */
static char load_error[2048] = "";
static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;

/* --- the Python C API, looked up at run time --------------------------------------------------- */
typedef struct _object PyObject;

#define PYTHON_API(X) \
    X(int, PyGILState_Ensure, (void)) \
    X(void, PyGILState_Release, (int)) \
    X(void, Py_IncRef, (PyObject*)) \
    X(void, Py_DecRef, (PyObject*)) \
    X(PyObject*, PyImport_ImportModule, (const char*)) \
    X(PyObject*, PyObject_GetAttr, (PyObject*, PyObject*)) \
    X(PyObject*, PyUnicode_InternFromString, (const char*)) \
    X(PyObject*, PyObject_CallObject, (PyObject*, PyObject*)) \
    X(PyObject*, PyObject_Str, (PyObject*)) \
    X(int, PyObject_IsTrue, (PyObject*)) \
    X(PyObject*, PyTuple_New, (long)) \
    X(int, PyTuple_SetItem, (PyObject*, long, PyObject*)) \
    X(PyObject*, PyList_New, (long)) \
    X(int, PyList_SetItem, (PyObject*, long, PyObject*)) \
    X(PyObject*, PyList_GetItem, (PyObject*, long)) \
    X(long, PyList_Size, (PyObject*)) \
    X(int, PyList_Insert, (PyObject*, long, PyObject*)) \
    X(int, PyList_SetSlice, (PyObject*, long, long, PyObject*)) \
    X(long, PySequence_Index, (PyObject*, PyObject*)) \
    X(int, PySequence_DelItem, (PyObject*, long)) \
    X(PyObject*, PyLong_FromLong, (long)) \
    X(PyObject*, PyLong_FromUnsignedLong, (unsigned long)) \
    X(long, PyLong_AsLong, (PyObject*)) \
    X(PyObject*, PyFloat_FromDouble, (double)) \
    X(double, PyFloat_AsDouble, (PyObject*)) \
    X(PyObject*, PyBool_FromLong, (long)) \
    X(PyObject*, PyUnicode_FromString, (const char*)) \
    X(const char*, PyUnicode_AsUTF8, (PyObject*)) \
    X(PyObject*, PyBytes_FromStringAndSize, (const char*, long)) \
    X(int, PyBytes_AsStringAndSize, (PyObject*, char**, long*)) \
    X(PyObject*, PyErr_Occurred, (void)) \
    X(void, PyErr_Fetch, (PyObject**, PyObject**, PyObject**)) \
    X(void, PyErr_Restore, (PyObject*, PyObject*, PyObject*)) \
    X(void, PyErr_Clear, (void))

#define DECLARE_API(ret, name, args) ret(*name) args;
static struct { PYTHON_API(DECLARE_API) PyObject* none; int ready; } py;

/* 0 with a message when the process's libpython lacks a function */
static int resolve_python_api(void* lib, char* why, size_t size)
{
    if (py.ready) return 1;
#define RESOLVE_API(ret, name, args) \
    if ((py.name = (ret(*) args)dlsym(lib, #name)) == NULL) { \
        snprintf(why, size, "the process's libpython has no %s", #name); \
        return 0; \
    }
    PYTHON_API(RESOLVE_API)
    if ((py.none = (PyObject*)dlsym(lib, "_Py_NoneStruct")) == NULL) {
        snprintf(why, size, "the process's libpython has no _Py_NoneStruct");
        return 0;
    }
    py.ready = 1;
    return 1;
}

__attribute__((constructor)) static void nhfmu_load(void)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        /* no libpython in the process: load it with its symbols global for numpy and scipy */
        if ((own_python = dlopen(NHFMU_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) == NULL)
            snprintf(load_error, sizeof load_error, "cannot load %s: %s", NHFMU_LIBPYTHON, dlerror());
    }
}

/* Start the interpreter if none runs (a non-Python host, whoever loaded libpython): without
 * signal handlers, with the GIL released, never finalized. Returns 0 with a message in `why`
 * when it cannot. */
static int ensure_python(char* why, size_t size)
{
    if (load_error[0]) {
        snprintf(why, size, "%s", load_error);
        return 0;
    }
    void* lib = own_python ? own_python : RTLD_DEFAULT;
    int (*is_init)(void) = (int (*)(void))dlsym(lib, "Py_IsInitialized");
    const char* (*get_version)(void) = (const char* (*)(void))dlsym(lib, "Py_GetVersion");
    void (*init_ex)(int) = (void (*)(int))dlsym(lib, "Py_InitializeEx");
    void* (*save_thread)(void) = (void* (*)(void))dlsym(lib, "PyEval_SaveThread");
    void* (*decode)(const char*, size_t*) = (void* (*)(const char*, size_t*))dlsym(lib, "Py_DecodeLocale");
    void (*set_home)(const void*) = (void (*)(const void*))dlsym(lib, "Py_SetPythonHome");
    if (!is_init || !get_version || !init_ex || !save_thread) {
        snprintf(why, size, "the process's libpython lacks the embedding API");
        return 0;
    }
    pthread_mutex_lock(&python_lock);
    int ok = 1;
    if (!is_init()) {
        const char* version = get_version();
        size_t n = strlen(NHFMU_PYTHON_VERSION);
        if (n && (strncmp(version, NHFMU_PYTHON_VERSION, n) != 0 || version[n] != '.')) {
            snprintf(why, size,
                     "this FMU needs Python %s (built with %s) but the process has Python %.*s loaded "
                     "(LD_PRELOAD?): preload %s or no libpython at all (the FMU then loads it itself)",
                     NHFMU_PYTHON_VERSION, NHFMU_LIBPYTHON, (int)strcspn(version, " "), version,
                     NHFMU_LIBPYTHON);
            ok = 0;
        } else {
            /* else the interpreter guesses its prefix from the host program and may pick another
             * Python's standard library (e.g. /usr/lib) */
            static void* home = NULL;
            if (NHFMU_PYTHONHOME[0] && getenv("PYTHONHOME") == NULL) {
                if (set_home && decode && (home || (home = decode(NHFMU_PYTHONHOME, NULL)))) set_home(home);
                else setenv("PYTHONHOME", NHFMU_PYTHONHOME, 0);
            }
            init_ex(0);
            save_thread();
        }
    }
    if (ok) ok = resolve_python_api(lib, why, size);
    pthread_mutex_unlock(&python_lock);
    return ok;
}

/* o.<name> (new reference), the name made an interned string once per process: a fresh name
 * object per call would end up in the type attribute cache of the interpreter, one per call
 * until the cache is full */
static PyObject* attr(PyObject* o, const char* name)
{
    static struct { const char* key; PyObject* name; } names[48];
    static size_t count = 0;
    PyObject* interned = NULL;
    for (size_t i = 0; i < count && interned == NULL; i++)
        if (names[i].key == name || strcmp(names[i].key, name) == 0) interned = names[i].name;
    if (interned == NULL) {
        if ((interned = py.PyUnicode_InternFromString(name)) == NULL) return NULL;
        if (count < sizeof names / sizeof names[0]) {
            names[count].key = name;
            names[count++].name = interned;
        } else {
            PyObject* r = py.PyObject_GetAttr(o, interned);
            py.Py_DecRef(interned);
            return r;
        }
    }
    return py.PyObject_GetAttr(o, interned);
}

/* --- an instance ------------------------------------------------------------------------------ */
/* the first word of an instance and of a state of this layer: a pointer of another FMU (or freed)
 * is refused with fmi2Error instead of being dereferenced */
#define SHIM_MAGIC 0x4e48534du       /* "NHSM" */
#define SHIM_STATE_MAGIC 0x4e485353u /* "NHSS" */

typedef struct {
    unsigned magic;              /* SHIM_MAGIC */
    PyObject* slave;             /* the Python slave */
    PyObject* log_queue;         /* its list of pythonfmu LogMsg */
    PyObject* strings;           /* the values of the last fmi2GetString (kept alive for the host) */
    fmi2CallbackFunctions host;  /* the host's callbacks */
    char* name;
    char* resources;             /* the resources folder (a path) */
    int visible;
    int worst;                   /* worst status logged during the current call */
    int logging_on;
    int terminated;
    double last_successful_time;
} Shim;

/* pass a message on, as one line: as it is (most hosts, fmpy included, print it without
 * formatting), or through "%s" when it contains a '%' that a formatting host would misread */
static void host_log(const fmi2CallbackFunctions* f, fmi2String name, fmi2Status status, fmi2String category,
                     fmi2String message)
{
    if (f == NULL || f->logger == NULL || message == NULL) return;
    char* flat = NULL;
    if (strchr(message, '\n') && (flat = strdup(message)) != NULL) {
        size_t n = strlen(flat);
        while (n && (flat[n - 1] == '\n' || flat[n - 1] == ' ')) flat[--n] = '\0';
        for (char* c = flat; *c; c++)
            if (*c == '\n') *c = ' ';
        message = flat;
    }
    if (strchr(message, '%')) f->logger(f->componentEnvironment, name, status, category, "%s", message);
    else f->logger(f->componentEnvironment, name, status, category, message);
    free(flat);
}

static void shim_log(Shim* s, int status, const char* category, const char* message)
{
    if (status > s->worst) s->worst = status;
    if (category != NULL && strcmp(category, "logTerminate") == 0) s->terminated = 1;
    if (status != fmi2OK || s->logging_on)
        host_log(&s->host, s->name, (fmi2Status)status, category, message);
}

/* the slave's queued messages to the host (GIL held) */
static void drain_log(Shim* s)
{
    if (s->log_queue == NULL) return;
    long n = py.PyList_Size(s->log_queue);
    for (long i = 0; i < n; i++) {
        PyObject* item = py.PyList_GetItem(s->log_queue, i);
        PyObject* status = attr(item, "status");
        PyObject* category = attr(item, "category");
        PyObject* msg = attr(item, "msg");
        PyObject* text = msg ? py.PyObject_Str(msg) : NULL;
        PyObject* cat = (category && category != py.none) ? py.PyObject_Str(category) : NULL;
        int st = status ? (int)py.PyLong_AsLong(status) : fmi2Error;
        if (py.PyErr_Occurred()) py.PyErr_Clear();
        shim_log(s, st, cat ? py.PyUnicode_AsUTF8(cat) : NULL, text ? py.PyUnicode_AsUTF8(text) : "(no message)");
        PyObject* objs[] = {status, category, msg, text, cat};
        for (size_t k = 0; k < sizeof objs / sizeof objs[0]; k++)
            if (objs[k]) py.Py_DecRef(objs[k]);
    }
    if (n > 0) py.PyList_SetSlice(s->log_queue, 0, n, NULL);
}

/* the pending Python exception as "<what>: <Type>: <message>", logged as fmi2Fatal (GIL held) */
static fmi2Status python_failure(Shim* s, const fmi2CallbackFunctions* host, const char* name, const char* what)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.PyErr_Fetch(&type, &value, &tb);
    PyObject* type_name = type ? attr(type, "__name__") : NULL;
    PyObject* text = value ? py.PyObject_Str(value) : NULL;
    py.PyErr_Clear();
    char message[4096];
    snprintf(message, sizeof message, "%s: %s: %s", what,
             type_name ? py.PyUnicode_AsUTF8(type_name) : "Python exception",
             text ? py.PyUnicode_AsUTF8(text) : "(no message)");
    py.PyErr_Clear();
    PyObject* objs[] = {type, value, tb, type_name, text};
    for (size_t k = 0; k < sizeof objs / sizeof objs[0]; k++)
        if (objs[k]) py.Py_DecRef(objs[k]);
    if (s) {
        drain_log(s);
        shim_log(s, fmi2Fatal, "logStatusFatal", message);
    } else {
        host_log(host, name, fmi2Fatal, "logStatusFatal", message);
    }
    return fmi2Fatal;
}

/* a new slave for the resources folder `s->resources` (GIL held; a failure is logged):
 * nhfmu_bootstrap.instantiate(folder, name, visible) with the folder on sys.path for the call */
static PyObject* new_slave(Shim* s, const fmi2CallbackFunctions* host)
{
    PyObject* sys = py.PyImport_ImportModule("sys");
    PyObject* path = sys ? attr(sys, "path") : NULL;
    PyObject* folder = py.PyUnicode_FromString(s->resources);
    PyObject* slave = NULL;
    if (path && folder && py.PyList_Insert(path, 0, folder) == 0) {
        PyObject* boot = py.PyImport_ImportModule("nhfmu_bootstrap");
        PyObject* make = boot ? attr(boot, "instantiate") : NULL;
        PyObject* args = make ? py.PyTuple_New(3) : NULL;
        if (args) {
            py.Py_IncRef(folder);
            py.PyTuple_SetItem(args, 0, folder);
            py.PyTuple_SetItem(args, 1, py.PyUnicode_FromString(s->name));
            py.PyTuple_SetItem(args, 2, py.PyBool_FromLong(s->visible));
            slave = py.PyObject_CallObject(make, args);
            py.Py_DecRef(args);
        }
        if (make) py.Py_DecRef(make);
        if (boot) py.Py_DecRef(boot);
        /* off sys.path again, keeping the exception of a failure for the message */
        PyObject *type, *value, *tb;
        py.PyErr_Fetch(&type, &value, &tb);
        long at = py.PySequence_Index(path, folder);
        if (at >= 0) py.PySequence_DelItem(path, at);
        py.PyErr_Clear();
        py.PyErr_Restore(type, value, tb);
    }
    if (slave == NULL) python_failure(NULL, host, s->name, "fmi2Instantiate");
    if (folder) py.Py_DecRef(folder);
    if (path) py.Py_DecRef(path);
    if (sys) py.Py_DecRef(sys);
    return slave;
}

/* a folder from the resource location URI: file:///a%20b, file:/a, or a bare path */
static char* resources_folder(const char* uri)
{
    if (uri == NULL) return strdup("");
    const char* p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    char* out = malloc(strlen(p) + 1);
    if (out == NULL) return NULL;
    char* o = out;
    for (; *p; p++) {
        unsigned int c;
        if (p[0] == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &c) == 1) {
            *o++ = (char)c;
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    while (o > out + 1 && o[-1] == '/') o--;
    *o = '\0';
    return out;
}

static void release_slave(Shim* s)
{
    PyObject* objs[] = {s->slave, s->log_queue, s->strings};
    for (size_t k = 0; k < sizeof objs / sizeof objs[0]; k++)
        if (objs[k]) py.Py_DecRef(objs[k]);
    s->slave = s->log_queue = s->strings = NULL;
}

/* (GIL held) 0 when the slave could not be made (logged) */
static int attach_slave(Shim* s, const fmi2CallbackFunctions* host)
{
    PyObject* slave = new_slave(s, host);
    if (slave == NULL) return 0;
    PyObject* queue = attr(slave, "log_queue");
    if (queue == NULL) {
        py.Py_DecRef(slave);
        python_failure(NULL, host, s->name, "fmi2Instantiate (log_queue)");
        return 0;
    }
    release_slave(s);
    s->slave = slave;
    s->log_queue = queue;
    return 1;
}

/* --- calling the slave ------------------------------------------------------------------------- */
/* slave.<method>(*args) (GIL held; steals args, may be NULL for no arguments); NULL on an
 * exception, which is logged as fmi2Fatal */
static PyObject* call(Shim* s, const char* method, PyObject* args)
{
    PyObject* f = attr(s->slave, method);
    PyObject* result = NULL;
    if (f != NULL) {
        if (args == NULL) args = py.PyTuple_New(0);
        result = py.PyObject_CallObject(f, args);
        py.Py_DecRef(f);
    }
    if (args) py.Py_DecRef(args);
    if (result == NULL) {
        char what[128];
        snprintf(what, sizeof what, "%s raised", method);
        python_failure(s, NULL, NULL, what);
    } else {
        drain_log(s);
    }
    return result;
}

static PyObject* args1(PyObject* a)
{
    PyObject* t = py.PyTuple_New(1);
    py.PyTuple_SetItem(t, 0, a);
    return t;
}

static PyObject* args2(PyObject* a, PyObject* b)
{
    PyObject* t = py.PyTuple_New(2);
    py.PyTuple_SetItem(t, 0, a);
    py.PyTuple_SetItem(t, 1, b);
    return t;
}

static PyObject* vr_list(const fmi2ValueReference vr[], size_t n)
{
    PyObject* list = py.PyList_New((long)n);
    for (size_t i = 0; i < n; i++) py.PyList_SetItem(list, (long)i, py.PyLong_FromUnsignedLong(vr[i]));
    return list;
}

/* the status of a call: fmi2Fatal on an exception, else the worst logged one (at least `st`) */
static fmi2Status merged(Shim* s, PyObject* result, fmi2Status st)
{
    if (result == NULL) return fmi2Fatal;
    if ((int)st < s->worst) st = (fmi2Status)s->worst;
    return st;
}

#define S ((Shim*)c)
#define IS_SHIM(c) ((c) != NULL && ((Shim*)(c))->magic == SHIM_MAGIC)
#define BEGIN \
    if (!IS_SHIM(c)) return fmi2Error; \
    S->worst = fmi2OK; \
    int gil_ = py.PyGILState_Ensure();
#define END(status) \
    py.PyGILState_Release(gil_); \
    return (status);

/* slave.<method>(*args) with the status of the call */
static fmi2Status simple_call(fmi2Component c, const char* method, PyObject* (*make_args)(void*), void* data)
{
    BEGIN
    PyObject* r = call(S, method, make_args ? make_args(data) : NULL);
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    END(st)
}

/* --- FMI ----------------------------------------------------------------------------------------- */
const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char why[1024];
    (void)fmuGUID;
    if (fmuType != fmi2CoSimulation) {
        host_log(functions, instanceName, fmi2Error, "logStatusError", "this FMU supports co-simulation only");
        return NULL;
    }
    if (!ensure_python(why, sizeof why)) {
        host_log(functions, instanceName, fmi2Fatal, "logStatusFatal", why);
        return NULL;
    }
    Shim* s = (Shim*)calloc(1, sizeof(Shim));
    if (s == NULL) return NULL;
    s->magic = SHIM_MAGIC;
    if (functions) s->host = *functions;
    s->logging_on = loggingOn;
    s->visible = visible;
    s->name = strdup(instanceName ? instanceName : "");
    s->resources = resources_folder(fmuResourceLocation);
    int ok = 0;
    if (s->name && s->resources) {
        int gil = py.PyGILState_Ensure();
        ok = attach_slave(s, functions);
        if (ok) drain_log(s);
        py.PyGILState_Release(gil);
    }
    if (!ok) {
        free(s->resources);
        free(s->name);
        free(s);
        return NULL;
    }
    return (fmi2Component)s;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!IS_SHIM(c)) return;
    int gil = py.PyGILState_Ensure();
    release_slave(S);
    py.PyGILState_Release(gil);
    S->magic = 0;
    free(S->resources);
    free(S->name);
    free(S);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    (void)n;
    (void)categories;
    if (!IS_SHIM(c)) return fmi2Error;
    S->logging_on = loggingOn;
    return fmi2OK;
}

typedef struct { double start, stop, tolerance; int has_stop, has_tolerance; } Experiment;
static PyObject* experiment_args(void* data)
{
    Experiment* e = (Experiment*)data;
    PyObject* t = py.PyTuple_New(3);
    py.PyTuple_SetItem(t, 0, py.PyFloat_FromDouble(e->start));
    if (!e->has_stop) py.Py_IncRef(py.none);
    py.PyTuple_SetItem(t, 1, e->has_stop ? py.PyFloat_FromDouble(e->stop) : py.none);
    if (!e->has_tolerance) py.Py_IncRef(py.none);
    py.PyTuple_SetItem(t, 2, e->has_tolerance ? py.PyFloat_FromDouble(e->tolerance) : py.none);
    return t;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1)
{
    if (!IS_SHIM(c)) return fmi2Error;
    Experiment e = {t0, t1, tol, sd, td};
    fmi2Status st = simple_call(c, "setup_experiment", experiment_args, &e);
    if (st <= fmi2Warning) S->last_successful_time = t0;  /* not a refused (non-finite) time */
    return st;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return simple_call(c, "enter_initialization_mode", NULL, NULL); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return simple_call(c, "exit_initialization_mode", NULL, NULL); }
fmi2Status fmi2Terminate(fmi2Component c) { return simple_call(c, "terminate", NULL, NULL); }

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN
    /* a new slave in its start state, as pythonfmu does */
    fmi2Status st = attach_slave(S, &S->host) ? fmi2OK : fmi2Fatal;
    if (st == fmi2OK) {
        drain_log(S);
        S->terminated = 0;
        if (S->worst > (int)st) st = (fmi2Status)S->worst;
    }
    END(st)
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    BEGIN
    PyObject* r = call(S, "get_real", args1(vr_list(vr, n)));
    for (size_t i = 0; r && i < n; i++) v[i] = py.PyFloat_AsDouble(py.PyList_GetItem(r, (long)i));
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    END(st)
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    BEGIN
    PyObject* r = call(S, "get_integer", args1(vr_list(vr, n)));
    for (size_t i = 0; r && i < n; i++) v[i] = (fmi2Integer)py.PyLong_AsLong(py.PyList_GetItem(r, (long)i));
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    END(st)
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    BEGIN
    PyObject* r = call(S, "get_boolean", args1(vr_list(vr, n)));
    for (size_t i = 0; r && i < n; i++) v[i] = py.PyObject_IsTrue(py.PyList_GetItem(r, (long)i)) ? fmi2True : fmi2False;
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    END(st)
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    BEGIN
    PyObject* r = call(S, "get_string", args1(vr_list(vr, n)));
    PyObject* kept = r ? py.PyList_New((long)n) : NULL;
    for (size_t i = 0; kept && i < n; i++) {
        PyObject* text = py.PyObject_Str(py.PyList_GetItem(r, (long)i));
        v[i] = text ? py.PyUnicode_AsUTF8(text) : "";
        if (text) py.PyList_SetItem(kept, (long)i, text);
    }
    if (kept) {  /* the strings stay valid until the next fmi2GetString */
        if (S->strings) py.Py_DecRef(S->strings);
        S->strings = kept;
    }
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    END(st)
}

static fmi2Status set_values(fmi2Component c, const char* method, const fmi2ValueReference vr[], size_t n,
                             PyObject* values)
{
    PyObject* r = call(S, method, args2(vr_list(vr, n), values));
    fmi2Status st = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    return st;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    BEGIN
    PyObject* values = py.PyList_New((long)n);
    for (size_t i = 0; i < n; i++) py.PyList_SetItem(values, (long)i, py.PyFloat_FromDouble(v[i]));
    fmi2Status st = set_values(c, "set_real", vr, n, values);
    END(st)
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    BEGIN
    PyObject* values = py.PyList_New((long)n);
    for (size_t i = 0; i < n; i++) py.PyList_SetItem(values, (long)i, py.PyLong_FromLong(v[i]));
    fmi2Status st = set_values(c, "set_integer", vr, n, values);
    END(st)
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    BEGIN
    PyObject* values = py.PyList_New((long)n);
    for (size_t i = 0; i < n; i++) py.PyList_SetItem(values, (long)i, py.PyBool_FromLong(v[i]));
    fmi2Status st = set_values(c, "set_boolean", vr, n, values);
    END(st)
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    BEGIN
    PyObject* values = py.PyList_New((long)n);
    for (size_t i = 0; i < n; i++) py.PyList_SetItem(values, (long)i, py.PyUnicode_FromString(v[i] ? v[i] : ""));
    fmi2Status st = set_values(c, "set_string", vr, n, values);
    END(st)
}

/* an FMU state: the slave's (a Python object) and this layer's flags */
typedef struct { unsigned magic; PyObject* inner; int terminated; double last_successful_time; } ShimState;

/* `state` as a state of this layer, NULL (with an Error logged for `function`) when it is none:
 * NULL, of another FMU or freed */
static ShimState* shim_state(fmi2Component c, fmi2FMUstate state, const char* function)
{
    ShimState* st = (ShimState*)state;
    if (st != NULL && st->magic == SHIM_STATE_MAGIC && st->inner != NULL) return st;
    char message[160];
    snprintf(message, sizeof message, "%s: not a state of this FMU and interface", function);
    S->worst = fmi2OK;
    shim_log(S, fmi2Error, "logStatusError", message);
    return NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (!IS_SHIM(c) || state == NULL) return fmi2Error;
    ShimState* st = (ShimState*)calloc(1, sizeof(ShimState));
    if (st == NULL) return fmi2Error;
    BEGIN
    PyObject* r = call(S, "_get_fmu_state", NULL);
    fmi2Status status = merged(S, r, fmi2OK);
    if (status > fmi2Warning) {
        if (r) py.Py_DecRef(r);
        free(st);
    } else {
        st->magic = SHIM_STATE_MAGIC;
        st->inner = r;
        st->terminated = S->terminated;
        st->last_successful_time = S->last_successful_time;
        *state = (fmi2FMUstate)st;
    }
    END(status)
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    if (!IS_SHIM(c)) return fmi2Error;
    ShimState* st = shim_state(c, state, "fmi2SetFMUstate");
    if (st == NULL) return fmi2Error;
    BEGIN
    py.Py_IncRef(st->inner);
    PyObject* r = call(S, "_set_fmu_state", args1(st->inner));
    fmi2Status status = merged(S, r, fmi2OK);
    if (r) py.Py_DecRef(r);
    if (status <= fmi2Warning) {
        S->terminated = st->terminated;
        S->last_successful_time = st->last_successful_time;
    }
    END(status)
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (state == NULL || *state == NULL) return fmi2OK;
    if (!IS_SHIM(c)) return fmi2Error;
    ShimState* st = shim_state(c, *state, "fmi2FreeFMUstate");
    if (st == NULL) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    py.Py_DecRef(st->inner);
    py.PyGILState_Release(gil);
    st->magic = 0;
    free(st);
    *state = NULL;
    return fmi2OK;
}

/* the bytes of a state (new reference), NULL on an exception (logged): the slave's state with
 * this layer's flags, so that a deserialized state restores them as fmi2SetFMUstate does */
static PyObject* state_bytes(Shim* s, ShimState* st)
{
    PyObject* args = py.PyTuple_New(3);
    py.Py_IncRef(st->inner);
    py.PyTuple_SetItem(args, 0, st->inner);
    py.PyTuple_SetItem(args, 1, py.PyBool_FromLong(st->terminated));
    py.PyTuple_SetItem(args, 2, py.PyFloat_FromDouble(st->last_successful_time));
    return call(s, "_fmu_state_to_bytes", args);
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    if (!IS_SHIM(c) || size == NULL) return fmi2Error;
    ShimState* st = shim_state(c, state, "fmi2SerializedFMUstateSize");
    if (st == NULL) return fmi2Error;
    BEGIN
    PyObject* b = state_bytes(S, st);
    char* data;
    long n = 0;
    if (b && py.PyBytes_AsStringAndSize(b, &data, &n) == 0) *size = (size_t)n;
    fmi2Status status = merged(S, b, fmi2OK);
    if (b) py.Py_DecRef(b);
    END(status)
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    if (!IS_SHIM(c)) return fmi2Error;
    ShimState* st = shim_state(c, state, "fmi2SerializeFMUstate");
    if (st == NULL) return fmi2Error;
    BEGIN
    PyObject* b = state_bytes(S, st);
    char* data;
    long n = 0;
    fmi2Status status = merged(S, b, fmi2OK);
    if (b && py.PyBytes_AsStringAndSize(b, &data, &n) == 0 && (size_t)n <= size) {
        memcpy(bytes, data, (size_t)n);
    } else if (b) {
        shim_log(S, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: the buffer is smaller than the state");
        status = fmi2Error;
    }
    if (b) py.Py_DecRef(b);
    END(status)
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state)
{
    if (!IS_SHIM(c) || state == NULL) return fmi2Error;
    ShimState* st = (ShimState*)calloc(1, sizeof(ShimState));
    if (st == NULL) return fmi2Error;
    BEGIN
    /* [the slave's state, terminated, last successful time] (state_bytes), None if refused */
    PyObject* r = call(S, "_fmu_state_from_bytes", args1(py.PyBytes_FromStringAndSize(bytes, (long)size)));
    fmi2Status status = merged(S, r, fmi2OK);
    if (status > fmi2Warning) {
        free(st);
    } else {
        st->magic = SHIM_STATE_MAGIC;
        st->inner = py.PyList_GetItem(r, 0);
        py.Py_IncRef(st->inner);
        st->terminated = py.PyObject_IsTrue(py.PyList_GetItem(r, 1));
        st->last_successful_time = py.PyFloat_AsDouble(py.PyList_GetItem(r, 2));
        *state = (fmi2FMUstate)st;
    }
    if (r) py.Py_DecRef(r);
    END(status)
}

static fmi2Status unsupported(fmi2Component c, const char* what)
{
    if (!IS_SHIM(c)) return fmi2Error;
    char message[160];
    snprintf(message, sizeof message, "%s is not supported by this FMU", what);
    S->worst = fmi2OK;
    shim_log(S, fmi2Error, "logStatusError", message);
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

typedef struct { double t, h; } StepArgs;
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    if (!IS_SHIM(c)) return fmi2Error;
    if (S->terminated) {
        S->worst = fmi2OK;
        shim_log(S, fmi2Error, "logStatusError",
                 "fmi2DoStep refused: the FMU has terminated (see the earlier message); reset it or restore a state");
        return fmi2Error;
    }
    BEGIN
    PyObject* r = call(S, "do_step", args2(py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h)));
    fmi2Status st;
    if (r == NULL) {
        st = fmi2Fatal;
    } else if (!py.PyObject_IsTrue(r)) {
        st = fmi2Discard;
    } else {
        st = merged(S, r, fmi2OK);
        if (st == fmi2OK || st == fmi2Warning) S->last_successful_time = t + h;
    }
    if (r) py.Py_DecRef(r);
    END(st)
}
fmi2Status fmi2CancelStep(fmi2Component c)
{
    (void)c;
    return fmi2Error;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value)
{
    if (!IS_SHIM(c) || value == NULL) return fmi2Error;
    if (s == fmi2DoStepStatus) { *value = S->terminated ? fmi2Discard : fmi2OK; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    if (!IS_SHIM(c) || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = S->last_successful_time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value)
{
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value)
{
    if (!IS_SHIM(c) || value == NULL) return fmi2Error;
    if (s == fmi2Terminated) { *value = S->terminated ? fmi2True : fmi2False; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value)
{
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
