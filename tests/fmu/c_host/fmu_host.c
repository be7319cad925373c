/* A minimal FMI 2.0 co-simulation host in C (no Python): loads an unzipped FMU's binary with
 * dlopen, sets Real parameters given on the command line, steps with a fixed communication step
 * and prints the requested Real outputs as CSV (time first, %.17g) or as raw doubles (-b).
 *
 *   fmu_host [options] <unzipped-fmu-dir> <modelIdentifier> <guid> <stop> <step> <vr,vr,...>
 *            [vr=value ...]
 *
 *   -n K   K instances one after the other (instantiate, initialize, step to stop, terminate,
 *          free); the CSV is the last instance's
 *   -q     print only the last row
 *   -b     write the rows as raw doubles (time, then the outputs) instead of CSV: a host that
 *          records its results in binary, so that formatting text does not dominate a benchmark
 *   -d     dlclose the FMU's binary before returning from main (default: leave it to the exit)
 *   -m W   print "rss_kB warm=<after instance W> last=<after the last>" to stderr
 *
 * Build: gcc -O2 -I <fmpy>/c-code fmu_host.c -o fmu_host -ldl
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    fprintf(stderr, "[%s][%d][%s] %s\n", name ? name : "", (int)status, category ? category : "", message);
}

static long rss_kB(void)
{
    FILE* f = fopen("/proc/self/status", "r");
    char line[256];
    long kB = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0) kB = atol(line + 6);
    if (f) fclose(f);
    return kB;
}

#define LOAD(name) name##TYPE* name = (name##TYPE*)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

int main(int argc, char** argv)
{
    long instances = 1;
    long warm = 0;
    int quiet = 0, binary = 0, close_lib = 0, opt;
    while ((opt = getopt(argc, argv, "n:qbdm:")) != -1) {
        if (opt == 'n') instances = atol(optarg);
        else if (opt == 'q') quiet = 1;
        else if (opt == 'b') binary = 1;
        else if (opt == 'd') close_lib = 1;
        else if (opt == 'm') warm = atol(optarg);
        else return 2;
    }
    argv += optind - 1;
    argc -= optind - 1;
    if (argc < 7 || instances < 1) {
        fprintf(stderr, "usage: fmu_host [-n K] [-q] [-b] [-d] [-m W] dir modelIdentifier guid stop step vrs [vr=value ...]\n");
        return 2;
    }
    const char* dir = argv[1];
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, argv[2]);
    void* lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    double stop = atof(argv[4]), step = atof(argv[5]);
    fmi2ValueReference vrs[256];
    size_t nvr = 0;
    char* list = strdup(argv[6]);
    for (char* tok = strtok(list, ","); tok && nvr < 256; tok = strtok(NULL, ",")) vrs[nvr++] = (fmi2ValueReference)atoi(tok);
    free(list);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    long rss_warm = 0;
    for (long run = 0; run < instances; run++) {
        int print = run == instances - 1;
        fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2True);
        if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
        if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop) > fmi2Warning) return 4;
        if (fmi2EnterInitializationMode(c) > fmi2Warning) return 4;
        for (int i = 7; i < argc; i++) {
            fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[i]);
            const char* eq = strchr(argv[i], '=');
            fmi2Real value = eq ? atof(eq + 1) : 0.0;
            if (fmi2SetReal(c, &vr, 1, &value) > fmi2Warning) { fprintf(stderr, "fmi2SetReal refused\n"); return 5; }
        }
        if (fmi2ExitInitializationMode(c) > fmi2Warning) { fprintf(stderr, "exit init failed\n"); return 4; }
        fmi2Real values[256];
        long n = (long)(stop / step + 0.5);
        for (long k = 0; k <= n; k++) {
            double t = k * step;
            if (print && (!quiet || k == n)) {
                if (fmi2GetReal(c, vrs, nvr, values) > fmi2Warning) return 6;
                if (binary) {
                    fwrite(&t, sizeof t, 1, stdout);
                    fwrite(values, sizeof values[0], nvr, stdout);
                } else {
                    printf("%.17g", t);
                    for (size_t i = 0; i < nvr; i++) printf(",%.17g", values[i]);
                    printf("\n");
                }
            }
            if (k < n && fmi2DoStep(c, t, step, fmi2True) > fmi2Warning) { fprintf(stderr, "doStep failed at %g\n", t); return 7; }
        }
        if (fmi2Terminate(c) > fmi2Warning) { fprintf(stderr, "fmi2Terminate failed\n"); return 8; }
        fmi2FreeInstance(c);
        if (run + 1 == warm) rss_warm = rss_kB();
    }
    if (warm > 0) fprintf(stderr, "rss_kB warm=%ld last=%ld\n", rss_warm, rss_kB());
    fflush(stdout);
    if (close_lib && dlclose(lib) != 0) { fprintf(stderr, "dlclose failed: %s\n", dlerror()); return 9; }
    return 0;
}
