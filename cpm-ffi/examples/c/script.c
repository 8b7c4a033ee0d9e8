/* The firmware script of examples/firmware/src/script.rs, in C through the
 * cpm C API: the paper's RC tank (8 sonars, 10 cm cells) drives 40 rig
 * cycles around a box in a 3 m room (two of them bad input, which must be
 * rejected without a change), a hand-held sonar takes 8 single readings
 * into a 24 x 24 window map, and a team map fuses the robot's map (Eq. 6)
 * and the window. It prints the same `result:` lines as the Rust script,
 * which CI compares bit for bit (the f32 bits are printed).
 *
 * Build-time choices: SIDE (32, 64 or 128) the map side; CELLS_P8 for
 * 1-byte cells (float otherwise); PREBUILT_PATTERN to restore the sonar's
 * pattern from sop_values.h (written by the host test, `host_test
 * dump-pattern`) instead of building it. No libc: only the header's types. */
#include "script.h"

#include "script_data.h"

#ifdef PREBUILT_PATTERN
#include "sop_values.h"
#endif

#ifndef SIDE
#define SIDE 64
#endif
#ifdef CELLS_P8
typedef uint8_t cell_t;
#define CELL_TYPE CPM_CELL_P8
#else
typedef float cell_t;
#define CELL_TYPE CPM_CELL_F32
#endif
#define WINDOW 24
#define CELL 0.1f
#define ROOM 3.2f
#define WINDOW_ORIGIN 0.4f

/* The cells and handles: zeroed statics, so .bss (RAM, no flash). */
static cell_t map_cells[SIDE * SIDE];
static cell_t team_cells[SIDE * SIDE];
static cell_t window_cells[WINDOW * WINDOW];
static cpm_map map, team, window;
static cpm_pattern sop;
static cpm_rig rig;
#ifndef PREBUILT_PATTERN
static float sop_values[CPM_POLAROID_6500_10CM_ENTRIES];
#endif

/* ------------------------------------------------------------ printing */

typedef struct {
    char buf[200];
    unsigned len;
} line_t;

static line_t line;
static script_out_fn out_fn;

static void byte(char b) {
    if (line.len < sizeof line.buf) line.buf[line.len++] = b;
}
static void str(const char *s) {
    while (*s) byte(*s++);
}
static void dec(uint64_t v) {
    char d[20];
    int n = 0;
    do {
        d[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n) byte(d[--n]);
}
static void hex(uint32_t v) {
    str("0x");
    for (int k = 7; k >= 0; k--) {
        unsigned nib = (v >> (4 * k)) & 0xf;
        byte((char)(nib < 10 ? '0' + nib : 'a' + nib - 10));
    }
}
/* As the Rust script's: six decimals of a probability, by a saturating
 * conversion of p * 1e6 + 0.5 (display only; the bits are compared). */
static void prob(float p) {
    float x = p * 1.0e6f + 0.5f;
    uint32_t micro = !(x >= 0.0f) ? 0 : x >= 4294967296.0f ? UINT32_MAX : (uint32_t)x;
    if (micro > 1000000) micro = 1000000;
    byte((char)('0' + micro / 1000000));
    byte('.');
    uint32_t frac = micro % 1000000;
    for (uint32_t unit = 100000; unit > 0; unit /= 10) byte((char)('0' + frac / unit % 10));
}
static void end(void) {
    byte('\n');
    out_fn(line.buf, line.len);
    line.len = 0;
}

static uint32_t bits(float f) {
    union {
        float f;
        uint32_t u;
    } v = {f};
    return v.u;
}

/* -------------------------------------------------------------- script */

/* FNV-1a over the f32 bits of every cell's probability, row by row. */
static uint32_t checksum(const cpm_map *m) {
    cpm_map_info info;
    uint32_t h = 0x811c9dc5u;
    if (cpm_map_get_info(m, &info) != CPM_OK) return 0;
    for (uint32_t iy = 0; iy < info.height; iy++) {
        for (uint32_t ix = 0; ix < info.width; ix++) {
            float p = 0.0f;
            (void)cpm_map_probability(m, ix, iy, &p);
            uint32_t b = bits(p);
            for (int k = 0; k < 4; k++) h = (h ^ ((b >> (8 * k)) & 0xff)) * 0x01000193u;
        }
    }
    return h;
}

typedef struct {
    unsigned cycles_ok, cycles_rejected, rejected_changed;
    cpm_rig_update rig;
    unsigned singles_ok, singles_rejected;
    size_t singles_updated;
    unsigned merge_errors;
} summary_t;

int32_t script_boot(void) {
    /* The map's lower-left corner for a map centred on the room. */
    float o = 0.5f * (ROOM - (float)SIDE * CELL);
    cpm_fov sonar = cpm_fov_polaroid_6500();
    int32_t s;
    if ((s = cpm_map_place(&map, CELL_TYPE, map_cells, sizeof map_cells, SIDE, SIDE, CELL, o, o,
                           CPM_PAPER_LOWER, CPM_PAPER_UPPER)) != CPM_OK)
        return s;
    if ((s = cpm_map_place(&team, CELL_TYPE, team_cells, sizeof team_cells, SIDE, SIDE, CELL, o, o,
                           CPM_PAPER_LOWER, CPM_PAPER_UPPER)) != CPM_OK)
        return s;
    if ((s = cpm_map_place(&window, CELL_TYPE, window_cells, sizeof window_cells, WINDOW, WINDOW,
                           CELL, WINDOW_ORIGIN, WINDOW_ORIGIN, CPM_PAPER_LOWER,
                           CPM_PAPER_UPPER)) != CPM_OK)
        return s;
#ifdef PREBUILT_PATTERN
    s = cpm_pattern_restore(&sop, &sonar, CELL, 1, SOP_VALUES,
                            sizeof SOP_VALUES / sizeof SOP_VALUES[0]);
#else
    s = cpm_pattern_build(&sop, &sonar, CELL, 1, sop_values,
                          sizeof sop_values / sizeof sop_values[0]);
#endif
    if (s != CPM_OK) return s;
    return cpm_rig_rc_tank(&rig, &sop);
}

static void run(summary_t *s) {
    for (int c = 0; c < CPM_SCRIPT_CYCLES; c++) {
        uint32_t before = checksum(&map);
        cpm_rig_update u;
        if (cpm_map_update_rig(&map, &rig, CYCLE_POSES[c], CYCLE_READINGS[c], 8, &u) == CPM_OK) {
            s->cycles_ok++;
            s->rig.updated += u.updated;
            s->rig.off_map += u.off_map;
            s->rig.no_echo += u.no_echo;
            s->rig.ignored += u.ignored;
        } else {
            s->cycles_rejected++;
            s->rejected_changed += checksum(&map) != before;
        }
    }
    for (int k = 0; k < CPM_SCRIPT_SINGLES; k++) {
        cpm_update u;
        if (cpm_map_update(&window, &sop, SINGLE_POSES[k], SINGLE_READINGS[k], &u) == CPM_OK) {
            s->singles_ok++;
            s->singles_updated += u.updated;
        } else {
            s->singles_rejected++;
        }
    }
    if (cpm_map_merge(&team, &map) != CPM_OK) s->merge_errors++;
    /* The window's offset in the team map, cells. */
    uint32_t off = SIDE / 2 > 12 ? SIDE / 2 - 12 : 0;
    if (cpm_map_merge_window(&team, &window, off, off) != CPM_OK) s->merge_errors++;
}

static void report(const summary_t *s) {
    static const struct {
        const char *label;
        float x, y;
    } probes[6] = {
        {"left wall", 0.05f, 1.55f}, {"right wall", 3.05f, 1.05f}, {"floor", 0.65f, 1.55f},
        {"box face", 1.35f, 1.55f},  {"box inside", 1.65f, 1.55f}, {"corner", 0.05f, 0.05f},
    };
    cpm_map_info info = {0};
    (void)cpm_map_get_info(&map, &info);
    str("result: map ");
    dec(SIDE);
    str("x");
    dec(SIDE);
    str(" cells of ");
    dec(sizeof(cell_t));
    str(" B origin bits ");
    hex(bits(info.origin_x));
    end();
    str("result: cycles ok ");
    dec(s->cycles_ok);
    str(" rejected ");
    dec(s->cycles_rejected);
    str(" rejected-and-changed ");
    dec(s->rejected_changed);
    end();
    str("result: rig updated ");
    dec(s->rig.updated);
    str(" off-map ");
    dec(s->rig.off_map);
    str(" no-echo ");
    dec(s->rig.no_echo);
    str(" ignored ");
    dec(s->rig.ignored);
    end();
    str("result: singles ok ");
    dec(s->singles_ok);
    str(" rejected ");
    dec(s->singles_rejected);
    str(" updated ");
    dec(s->singles_updated);
    str(" merge errors ");
    dec(s->merge_errors);
    end();
    str("result: checksum map ");
    hex(checksum(&map));
    str(" window ");
    hex(checksum(&window));
    str(" team ");
    hex(checksum(&team));
    end();
    cpm_counts c;
    if (cpm_map_counts(&team, 0.65f, 0.35f, &c) == CPM_OK) {
        str("result: team occupied ");
        dec(c.occupied);
        str(" free ");
        dec(c.free);
        str(" unknown ");
        dec(c.unknown);
    } else {
        str("result: team counts failed");
    }
    end();
    /* The other queries: by index, world point to cell and back, and every
     * cell (hashed: index and probability bits). */
    uint32_t ix = 0, iy = 0;
    uint64_t shown_ix = 0;
    if (cpm_map_cell_of(&team, 1.35f, 1.55f, &ix, &iy) == CPM_OK) {
        shown_ix = ix;
    } else {
        shown_ix = SIZE_MAX;
        ix = UINT32_MAX;
        iy = 0;
    }
    float cx = CPM_SCRIPT_NAN, cy = CPM_SCRIPT_NAN, p = CPM_SCRIPT_NAN;
    (void)cpm_map_cell_center(&team, ix, iy, &cx, &cy);
    (void)cpm_map_probability(&team, ix, iy, &p);
    uint32_t h = 0x811c9dc5u;
    for (uint32_t y = 0; y < SIDE; y++) {
        for (uint32_t x = 0; x < SIDE; x++) {
            float q = 0.0f;
            (void)cpm_map_probability(&team, x, y, &q);
            uint32_t words[3] = {x, y, bits(q)};
            for (int k = 0; k < 3; k++) h = (h ^ words[k]) * 0x01000193u;
        }
    }
    str("result: box face cell ");
    dec(shown_ix);
    str(",");
    dec(iy);
    str(" centre bits ");
    hex(bits(cx));
    str(",");
    hex(bits(cy));
    str(" view p bits ");
    hex(bits(p));
    str(" p bits ");
    hex(bits(p));
    str(" iter hash ");
    hex(h);
    end();
    for (int k = 0; k < 6; k++) {
        float q;
        str("result: p ");
        str(probes[k].label);
        str(" = ");
        if (cpm_map_probability_at(&team, probes[k].x, probes[k].y, &q) == CPM_OK) {
            prob(q);
            str(" bits ");
            hex(bits(q));
        } else {
            str("off map");
        }
        end();
    }
}

int32_t script_main(script_out_fn out) {
    summary_t s = {0};
    out_fn = out;
    int32_t status = script_boot();
    if (status != CPM_OK) {
        str("boot failed: ");
        str(cpm_status_name(status));
        end();
        return status;
    }
    run(&s);
    report(&s);
    return CPM_OK;
}
