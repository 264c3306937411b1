/* The negative control of scripts/valgrind-fmus: a shared library that loses 1 kB per load
 * (allocated at load, never freed), the defect the check must catch. */
#include <stdlib.h>

static void *kept;

__attribute__((constructor)) static void on_load(void) {
    kept = malloc(1024);
}

int fmi2Dummy(void) { return kept != NULL; }
