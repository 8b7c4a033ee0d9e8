/* For CI's test of the link-time panic check: calls the library's
 * deliberately panicking function (feature `reachable-panic`), in place of
 * the script. This firmware must fail to link. */
#include "script.h"

uint8_t cpm_ffi_reachable_panic(size_t i);

int32_t script_main(script_out_fn out) {
    (void)out;
    return cpm_ffi_reachable_panic(7);
}
