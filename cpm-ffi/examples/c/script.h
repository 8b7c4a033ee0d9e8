/* The firmware script in C (script.c): boot, run, print the `result:` lines. */
#ifndef CPM_EXAMPLE_SCRIPT_H
#define CPM_EXAMPLE_SCRIPT_H

#include "cpm.h"

/* Where the script's text goes: `n` bytes, one whole line at a time. */
typedef void (*script_out_fn)(const char *bytes, size_t n);

/* Place the maps, build (or restore) the pattern, make the rig. */
int32_t script_boot(void);

/* Boot, run and print; CPM_OK or the status that stopped the boot. */
int32_t script_main(script_out_fn out);

#endif
