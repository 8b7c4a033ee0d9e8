/* The C API on the host, run under valgrind in CI:
 *
 *   host_test            checks every error path the API promises (NULL,
 *                        misaligned, wrong sizes, uninitialised, moved and
 *                        aliased handles, bad numbers, corrupt packets) and
 *                        that an error changes nothing, then runs a robot
 *                        and a leader link until the leader's copy equals
 *                        the robot's map bit for bit;
 *   host_test script     the firmware script (script.c), whose result:
 *                        lines CI compares with the Rust script's;
 *   host_test dump-pattern
 *                        the sonar's pattern values as C (sop_values.h),
 *                        for the firmwares that restore a prebuilt one.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cpm.h"
#include "script.h"

static int failures, checks;

#define EXPECT(cond)                                                          \
    do {                                                                      \
        checks++;                                                             \
        if (!(cond)) {                                                        \
            failures++;                                                       \
            fprintf(stderr, "%s:%d: FAILED: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                     \
    } while (0)
#define EXPECT_STATUS(call, want)                                                            \
    do {                                                                                     \
        int32_t got_ = (call);                                                               \
        checks++;                                                                            \
        if (got_ != (want)) {                                                                \
            failures++;                                                                      \
            fprintf(stderr, "%s:%d: %s returned %s, not %s\n", __FILE__, __LINE__, #call,   \
                    cpm_status_name(got_), cpm_status_name(want));                           \
        }                                                                                    \
    } while (0)

static void out(const char *bytes, size_t n) { fwrite(bytes, 1, n, stdout); }

static const cpm_pose AT = {1.6f, 1.6f, 0.3f};

static void test_map_errors(void) {
    static float cells[32 * 32];
    static uint8_t bytes[32 * 32 + 1];
    static cpm_map map, other, copy;
    EXPECT(cpm_map_bytes(CPM_CELL_F32, 32, 32) == sizeof cells);
    EXPECT(cpm_map_bytes(CPM_CELL_P16, 32, 32) == 2 * 32 * 32);
    EXPECT(cpm_map_bytes(9, 32, 32) == 0 && cpm_map_bytes(CPM_CELL_P8, 0, 32) == 0);
    EXPECT_STATUS(cpm_map_place(NULL, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_NULL);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, NULL, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_NULL);
    EXPECT_STATUS(cpm_map_place((cpm_map *)((char *)&map + 1), CPM_CELL_F32, cells, sizeof cells,
                                32, 32, 0.1f, 0, 0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_MISALIGNED);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, bytes + 1, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_MISALIGNED);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells - 4, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_SIZE);
    EXPECT_STATUS(cpm_map_place(&map, 7, cells, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_CELL_TYPE);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, 0, 0, 32, 0.1f, 0, 0, CPM_PAPER_LOWER,
                                CPM_PAPER_UPPER),
                  CPM_E_INVALID_DIMENSIONS);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.0f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_NON_POSITIVE_LENGTH);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, NAN, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_NON_FINITE);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, 0, 0, 0.7f,
                                0.2f),
                  CPM_E_INVALID_PROBABILITY);
    /* None of that touched the handle or the cells. */
    EXPECT(map.private_tag == 0 && cells[0] == 0.0f);
    float p = 0;
    EXPECT_STATUS(cpm_map_probability(&map, 0, 0, &p), CPM_E_HANDLE);
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT(cells[0] == 0.5f && cells[32 * 32 - 1] == 0.5f);
    EXPECT_STATUS(cpm_map_probability(&map, 31, 31, &p), CPM_OK);
    EXPECT(p == 0.5f);
    EXPECT_STATUS(cpm_map_probability(&map, 32, 0, &p), CPM_E_OFF_MAP);
    EXPECT_STATUS(cpm_map_probability(&map, 0, 0, NULL), CPM_E_NULL);
    EXPECT_STATUS(cpm_map_probability(&map, 0, 0, (float *)((char *)&p + 1)), CPM_E_MISALIGNED);
    EXPECT_STATUS(cpm_map_probability_at(&map, 3.25f, 0.0f, &p), CPM_E_OFF_MAP);
    EXPECT_STATUS(cpm_map_probability_at(&map, NAN, 0.0f, &p), CPM_E_OFF_MAP);
    /* A copied handle is refused: its address is not the one it was
     * placed at. */
    memcpy(&copy, &map, sizeof map);
    EXPECT_STATUS(cpm_map_probability(&copy, 0, 0, &p), CPM_E_HANDLE);
    /* Aliasing: the same map twice, and two maps over the same cells. */
    EXPECT_STATUS(cpm_map_merge(&map, &map), CPM_E_ALIASED);
    EXPECT_STATUS(cpm_map_place(&other, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_merge(&map, &other), CPM_E_ALIASED);
    /* A pattern handle given as a map. */
    static cpm_pattern not_a_map;
    EXPECT_STATUS(cpm_map_clear((cpm_map *)(void *)&not_a_map), CPM_E_HANDLE);
    cpm_counts counts;
    EXPECT_STATUS(cpm_map_counts(&map, 0.35f, 0.65f, &counts), CPM_E_INVALID_PROBABILITY);
    EXPECT_STATUS(cpm_map_counts(&map, 0.65f, 0.35f, &counts), CPM_OK);
    EXPECT(counts.unknown == 32 * 32 && counts.free == 0 && counts.occupied == 0);
    uint32_t ix, iy;
    EXPECT_STATUS(cpm_map_cell_of(&map, 0.15f, 0.25f, &ix, &iy), CPM_OK);
    EXPECT(ix == 1 && iy == 2);
    float cx, cy;
    EXPECT_STATUS(cpm_map_cell_center(&map, 1, 2, &cx, &cy), CPM_OK);
    EXPECT(fabsf(cx - 0.15f) < 1e-6f && fabsf(cy - 0.25f) < 1e-6f);
    cpm_map_info info;
    EXPECT_STATUS(cpm_map_get_info(&map, &info), CPM_OK);
    EXPECT(info.width == 32 && info.height == 32 && info.cell_type == CPM_CELL_F32 &&
           info.lower == (float)CPM_PAPER_LOWER && info.upper == (float)CPM_PAPER_UPPER);
}

static void test_updates(void) {
    static float cells[32 * 32], before[32 * 32], sop_buf[CPM_POLAROID_6500_10CM_ENTRIES];
    static uint16_t p16_cells[32 * 32];
    static uint8_t p8_cells[32 * 32];
    static cpm_map map, p16, p8;
    static cpm_pattern sop, restored;
    static cpm_rig rig;
    cpm_fov sonar = cpm_fov_polaroid_6500();
    EXPECT(cpm_pattern_capacity(&sonar, 0.1f, 1) == CPM_POLAROID_6500_10CM_ENTRIES);
    EXPECT(cpm_pattern_capacity(&sonar, 0.1f, 0) == 0 && cpm_pattern_capacity(NULL, 0.1f, 1) == 0);
    EXPECT_STATUS(cpm_pattern_build(&sop, &sonar, 0.1f, 1, sop_buf, 10), CPM_E_CAPACITY_TOO_SMALL);
    EXPECT_STATUS(cpm_pattern_build(&sop, &sonar, 0.1f, 0, sop_buf, 84), CPM_E_INVALID_OVERSAMPLE);
    cpm_fov bad = sonar;
    bad.angle = 4.0f;
    EXPECT_STATUS(cpm_pattern_build(&sop, &bad, 0.1f, 1, sop_buf, 84), CPM_E_INVALID_ANGLE);
    bad = sonar;
    bad.no_echo = 9;
    EXPECT_STATUS(cpm_pattern_build(&sop, &bad, 0.1f, 1, sop_buf, 84), CPM_E_ARGUMENT);
    EXPECT(sop.private_tag == 0);
    EXPECT_STATUS(cpm_pattern_build(&sop, &sonar, 0.1f, 1, sop_buf, 84), CPM_OK);
    const float *values = NULL;
    size_t count = 0;
    EXPECT_STATUS(cpm_pattern_values(&sop, &values, &count), CPM_OK);
    EXPECT(values == sop_buf && count == 84);
    EXPECT_STATUS(cpm_pattern_restore(&restored, &sonar, 0.1f, 1, sop_buf, 83),
                  CPM_E_CAPACITY_TOO_SMALL);
    static float longer[85];
    memcpy(longer, sop_buf, sizeof sop_buf);
    EXPECT_STATUS(cpm_pattern_restore(&restored, &sonar, 0.1f, 1, longer, 85),
                  CPM_E_INVALID_DIMENSIONS);
    longer[3] = 0.7f;
    EXPECT_STATUS(cpm_pattern_restore(&restored, &sonar, 0.1f, 1, longer, 84),
                  CPM_E_INVALID_PROBABILITY);
    EXPECT(restored.private_tag == 0);
    EXPECT_STATUS(cpm_pattern_restore(&restored, &sonar, 0.1f, 1, sop_buf, 84), CPM_OK);

    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    cpm_update u;
    memcpy(before, cells, sizeof cells);
    EXPECT_STATUS(cpm_map_update(&map, &sop, AT, NAN, &u), CPM_E_NON_FINITE);
    EXPECT_STATUS(cpm_map_update(&map, &sop, AT, -1.0f, &u), CPM_E_NEGATIVE_RANGE);
    cpm_pose off = {-1.0f, 1.0f, 0.0f};
    EXPECT_STATUS(cpm_map_update(&map, &sop, off, 1.0f, &u), CPM_E_POSE_OFF_MAP);
    EXPECT(memcmp(before, cells, sizeof cells) == 0);
    EXPECT_STATUS(cpm_map_update(&map, &sop, AT, 1.0f, NULL), CPM_OK);
    EXPECT_STATUS(cpm_map_update(&map, &restored, AT, 1.0f, &u), CPM_OK);
    EXPECT(u.updated > 0 && u.outcome == CPM_OUTCOME_ECHO);
    EXPECT_STATUS(cpm_map_update(&map, &sop, AT, 2.0f, &u), CPM_OK);
    EXPECT(u.outcome == CPM_OUTCOME_NO_ECHO);
    EXPECT_STATUS(cpm_map_update(&map, &sop, AT, 0.2f, &u), CPM_OK);
    EXPECT(u.outcome == CPM_OUTCOME_BELOW_MIN_RANGE && u.updated == 0);

    float readings[8] = {1.0f, 1.2f, 2.0f, 0.9f, 1.5f, 0.7f, 0.8f, 1.9f};
    cpm_rig_update r;
    EXPECT_STATUS(cpm_map_update_rig(&map, &rig, AT, readings, 8, &r), CPM_E_HANDLE);
    EXPECT_STATUS(cpm_rig_init(&rig), CPM_OK);
    size_t index = 99;
    cpm_pose front = {0.25f, 0.0f, 0.0f}, far = {2000.0f, 0.0f, 0.0f};
    EXPECT_STATUS(cpm_rig_add(&rig, far, &sop, &index), CPM_E_LENGTH_OUT_OF_RANGE);
    EXPECT_STATUS(cpm_rig_add(&rig, front, &sop, &index), CPM_OK);
    EXPECT(index == 0);
    for (int k = 1; k < CPM_RIG_MAX_SENSORS; k++) EXPECT_STATUS(cpm_rig_add(&rig, front, &sop, NULL), CPM_OK);
    EXPECT_STATUS(cpm_rig_add(&rig, front, &sop, NULL), CPM_E_RIG_FULL);
    EXPECT_STATUS(cpm_rig_rc_tank(&rig, &sop), CPM_OK);
    EXPECT_STATUS(cpm_rig_len(&rig, &count), CPM_OK);
    EXPECT(count == 8);
    memcpy(before, cells, sizeof cells);
    EXPECT_STATUS(cpm_map_update_rig(&map, &rig, AT, readings, 7, &r), CPM_E_READING_COUNT);
    size_t sensor = 99;
    EXPECT_STATUS(cpm_map_update_rig_sensor(&map, &rig, AT, readings, 7, &r, &sensor), CPM_E_READING_COUNT);
    EXPECT(sensor == CPM_NO_SENSOR);
    readings[5] = NAN;
    EXPECT_STATUS(cpm_map_update_rig(&map, &rig, AT, readings, 8, &r), CPM_E_NON_FINITE);
    EXPECT_STATUS(cpm_map_update_rig_sensor(&map, &rig, AT, readings, 8, &r, &sensor), CPM_E_NON_FINITE);
    EXPECT(sensor == 5);
    readings[2] = -1.0f;
    EXPECT_STATUS(cpm_map_update_rig_sensor(&map, &rig, AT, readings, 8, NULL, &sensor), CPM_E_NEGATIVE_RANGE);
    EXPECT(sensor == 2);
    readings[2] = 2.0f;
    EXPECT_STATUS(cpm_map_update_rig_sensor(&map, &rig, AT, readings, 8, &r, (size_t *)((uint8_t *)&sensor + 1)),
                  CPM_E_MISALIGNED);
    EXPECT(sensor == 2);
    EXPECT_STATUS(cpm_map_update_rig(&map, &rig, AT, NULL, 8, &r), CPM_E_NULL);
    EXPECT(memcmp(before, cells, sizeof cells) == 0);
    readings[5] = 0.7f;
    cpm_rig_update r2;
    memcpy(before, cells, sizeof cells);
    EXPECT_STATUS(cpm_map_update_rig_sensor(&map, &rig, AT, readings, 8, &r2, &sensor), CPM_OK);
    EXPECT(sensor == CPM_NO_SENSOR);
    memcpy(cells, before, sizeof cells);
    EXPECT_STATUS(cpm_map_update_rig(&map, &rig, AT, readings, 8, &r), CPM_OK);
    EXPECT(r.updated > 0 && r.no_echo == 1);
    EXPECT(memcmp(&r, &r2, sizeof r) == 0);

    /* Compact maps: misaligned 2-byte cells, then a merge across types. */
    EXPECT_STATUS(cpm_map_place(&p16, CPM_CELL_P16, (uint8_t *)p16_cells + 1, 2 * 32 * 32, 32, 32,
                                0.1f, 0, 0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_E_MISALIGNED);
    /* A clamp too narrow for 16-bit codes (a float map takes it). */
    EXPECT_STATUS(cpm_map_place(&p16, CPM_CELL_P16, p16_cells, sizeof p16_cells, 32, 32, 0.1f, 0,
                                0, 0.499f, 0.501f),
                  CPM_E_UNREPRESENTABLE_CLAMP);
    EXPECT_STATUS(cpm_map_place(&p16, CPM_CELL_P16, p16_cells, sizeof p16_cells, 32, 32, 0.1f, 0,
                                0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_place(&p8, CPM_CELL_P8, p8_cells, sizeof p8_cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_merge(&p16, &map), CPM_OK);
    EXPECT_STATUS(cpm_map_merge(&p8, &p16), CPM_OK);
    EXPECT_STATUS(cpm_map_update_rig(&p8, &rig, AT, readings, 8, &r), CPM_OK);
    float a, b;
    EXPECT_STATUS(cpm_map_probability_at(&map, 2.7f, 1.9f, &a), CPM_OK);
    EXPECT_STATUS(cpm_map_probability_at(&p16, 2.7f, 1.9f, &b), CPM_OK);
    EXPECT(fabsf(a - b) < 1e-4f);
    EXPECT_STATUS(cpm_map_merge_window(&map, &p8, 1, 0), CPM_E_WINDOW_OFF_MAP);
    static float small_cells[4 * 4];
    static cpm_map small;
    EXPECT_STATUS(cpm_map_place(&small, CPM_CELL_F32, small_cells, sizeof small_cells, 4, 4, 0.1f,
                                0, 0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_merge(&map, &small), CPM_E_GEOMETRY_MISMATCH);
    EXPECT_STATUS(cpm_map_merge_window(&map, &small, 28, 28), CPM_OK);
    /* A pattern for another cell size. */
    static float wide_buf[256];
    static cpm_pattern wide;
    size_t need = cpm_pattern_capacity(&sonar, 0.2f, 1);
    EXPECT(need > 0 && need <= 256);
    EXPECT_STATUS(cpm_pattern_build(&wide, &sonar, 0.2f, 1, wide_buf, 256), CPM_OK);
    EXPECT_STATUS(cpm_map_update(&map, &wide, AT, 1.0f, &u), CPM_E_CELL_SIZE_MISMATCH);
    EXPECT_STATUS(cpm_map_clear(&map), CPM_OK);
    EXPECT(cells[100] == 0.5f);
}

static void test_wire(void) {
    uint8_t buf[64];
    cpm_update_header h = {2, 7, 0};
    cpm_expect e = {0};
    static float cells[64 * 64];
    static cpm_map map;
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, cells, sizeof cells, 64, 64, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_expect(&map, &e), CPM_OK);
    /* The worked example of docs/WIRE.md. */
    EXPECT(e.fingerprint == 0xCC166382u && e.cells == 4096);
    h.fingerprint = e.fingerprint;
    cpm_change changes[3] = {{130, 0.7f}, {131, 0.3f}, {195, 0.9f}};
    cpm_encoded enc;
    EXPECT_STATUS(cpm_wire_encode_update(&h, changes, 3, buf, 12, &enc), CPM_E_SIZE);
    EXPECT_STATUS(cpm_wire_encode_update(&h, changes, 3, buf, sizeof buf, &enc), CPM_OK);
    static const uint8_t want[29] = {0x01, 0x01, 0x02, 0x07, 0x00, 0x82, 0x63, 0x16, 0xcc, 0x82,
                                     0x01, 0x33, 0x33, 0x33, 0x3f, 0x01, 0x9a, 0x99, 0x99, 0x3e,
                                     0x40, 0x66, 0x66, 0x66, 0x3f, 0x5b, 0x4d, 0xf2, 0xe2};
    EXPECT(enc.bytes == 29 && enc.changes == 3 && memcmp(buf, want, 29) == 0);
    cpm_packet pk;
    cpm_change got[4];
    EXPECT_STATUS(cpm_wire_decode(buf, enc.bytes, &e, &pk, got, 2), CPM_E_SIZE);
    EXPECT_STATUS(cpm_wire_decode(buf, enc.bytes, &e, &pk, got, 4), CPM_OK);
    EXPECT(pk.kind == CPM_PACKET_UPDATE && pk.robot == 2 && pk.sequence == 7 && pk.changes == 3 &&
           got[2].index == 195 && got[2].value == 0.9f);
    buf[12] ^= 1;
    EXPECT_STATUS(cpm_wire_decode(buf, enc.bytes, &e, &pk, got, 4), CPM_E_DECODE_CHECKSUM);
    EXPECT_STATUS(cpm_wire_decode(buf, 5, &e, &pk, got, 4), CPM_E_DECODE_TOO_SHORT);
    cpm_change unordered[2] = {{5, 0.7f}, {5, 0.3f}};
    EXPECT_STATUS(cpm_wire_encode_update(&h, unordered, 2, buf, sizeof buf, &enc),
                  CPM_E_ENCODE_NOT_INCREASING);
    cpm_change certain[1] = {{5, 1.0f}};
    EXPECT_STATUS(cpm_wire_encode_update(&h, certain, 1, buf, sizeof buf, &enc), CPM_E_ENCODE_VALUE);
    cpm_leader_packet ack = {3, 41, e.fingerprint, 9};
    size_t n = 0;
    EXPECT_STATUS(cpm_wire_encode_ack(&ack, buf, 16, &n), CPM_E_SIZE);
    EXPECT_STATUS(cpm_wire_encode_ack(&ack, buf, sizeof buf, &n), CPM_OK);
    EXPECT(n == CPM_LEADER_PACKET_LEN);
    EXPECT_STATUS(cpm_wire_decode(buf, n, &e, &pk, NULL, 0), CPM_OK);
    EXPECT(pk.kind == CPM_PACKET_ACK && pk.epoch == 9 && pk.sequence == 41);
    cpm_expect other = e;
    other.fingerprint ^= 1;
    EXPECT_STATUS(cpm_wire_decode(buf, n, &other, &pk, NULL, 0), CPM_E_DECODE_FINGERPRINT);
    EXPECT_STATUS(cpm_wire_encode_resync(&ack, buf, sizeof buf, &n), CPM_OK);
    EXPECT_STATUS(cpm_wire_decode(buf, n, &e, &pk, NULL, 0), CPM_OK);
    EXPECT(pk.kind == CPM_PACKET_RESYNC);
}

/* A robot maps and sends over a link that drops every third packet; its
 * leader applies what arrives. At the end the leader's slot holds the
 * robot's map bit for bit. */
static void test_link(void) {
    static float map_cells[32 * 32], sent_cells[32 * 32], slot_cells[32 * 32];
    static uint8_t p8_cells[32 * 32];
    static float sop_buf[CPM_POLAROID_6500_10CM_ENTRIES];
    static cpm_map map, sent, slot, p8;
    static cpm_pattern sop;
    static cpm_rig rig;
    static cpm_robot_link robot;
    static cpm_leader_link leader;
    cpm_fov sonar = cpm_fov_polaroid_6500();
    EXPECT_STATUS(cpm_map_place(&map, CPM_CELL_F32, map_cells, sizeof map_cells, 32, 32, 0.1f, 0,
                                0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_place(&sent, CPM_CELL_F32, sent_cells, sizeof sent_cells, 32, 32, 0.1f,
                                0, 0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_place(&slot, CPM_CELL_F32, slot_cells, sizeof slot_cells, 32, 32, 0.1f,
                                0, 0, CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_map_place(&p8, CPM_CELL_P8, p8_cells, sizeof p8_cells, 32, 32, 0.1f, 0, 0,
                                CPM_PAPER_LOWER, CPM_PAPER_UPPER),
                  CPM_OK);
    EXPECT_STATUS(cpm_pattern_build(&sop, &sonar, 0.1f, 1, sop_buf, 84), CPM_OK);
    EXPECT_STATUS(cpm_rig_rc_tank(&rig, &sop), CPM_OK);
    EXPECT_STATUS(cpm_robot_link_init(&robot, 4, &p8, 100, 50, 500), CPM_E_CELL_TYPE);
    EXPECT_STATUS(cpm_robot_link_init(&robot, 4, &map, 100, 50, 500), CPM_OK);
    EXPECT_STATUS(cpm_leader_link_init(&leader, 4, &slot, 77), CPM_OK);
    uint8_t packet[CPM_PACKET_OVERHEAD + CPM_LINK_MAX_CELLS * CPM_PACKET_MAX_CELL_LEN];
    uint8_t reply[CPM_LEADER_PACKET_LEN];
    cpm_change changed[CPM_LINK_MAX_CELLS];
    size_t n;
    EXPECT_STATUS(cpm_robot_link_poll(&robot, 0, &map, &sent, packet, 10, &n), CPM_E_SIZE);
    EXPECT_STATUS(cpm_robot_link_poll(&robot, 0, &map, &map, packet, sizeof packet, &n),
                  CPM_E_ALIASED);
    EXPECT_STATUS(cpm_robot_link_poll(&robot, 0, &map, &p8, packet, sizeof packet, &n),
                  CPM_E_CELL_TYPE);
    float readings[8] = {1.0f, 1.2f, 2.0f, 0.9f, 1.5f, 0.7f, 0.8f, 1.9f};
    unsigned sent_packets = 0, synced = 0;
    uint32_t now = 0;
    for (int step = 0; step < 400; step++, now += 20) {
        if (step < 40) {
            cpm_pose robot_pose = {1.0f + 0.03f * (float)step, 1.6f, 0.05f * (float)step};
            EXPECT_STATUS(cpm_map_update_rig(&map, &rig, robot_pose, readings, 8, NULL), CPM_OK);
        }
        EXPECT_STATUS(cpm_robot_link_poll(&robot, now, &map, &sent, packet, sizeof packet, &n),
                      CPM_OK);
        if (n == 0) continue;
        if (++sent_packets % 3 == 0) continue; /* lost on the way */
        cpm_received rc;
        EXPECT_STATUS(cpm_leader_link_receive(&leader, packet, n, &slot, changed,
                                              CPM_LINK_MAX_CELLS, reply, sizeof reply, &rc),
                      CPM_OK);
        if (!rc.reply || sent_packets % 5 == 0) continue; /* the reply lost */
        cpm_robot_event ev;
        EXPECT_STATUS(cpm_robot_link_receive(&robot, reply, CPM_LEADER_PACKET_LEN, &sent, &ev),
                      CPM_OK);
        synced += ev.kind == CPM_ROBOT_SYNCED;
    }
    cpm_robot_phase ph;
    EXPECT_STATUS(cpm_robot_link_phase(&robot, &ph), CPM_OK);
    EXPECT(ph.phase == CPM_PHASE_SYNCED && ph.epoch == 77 && synced >= 1);
    EXPECT(memcmp(map_cells, slot_cells, sizeof map_cells) == 0);
    /* A packet given to the wrong end, and a corrupt one: nothing changes. */
    cpm_robot_event ev;
    EXPECT_STATUS(cpm_robot_link_poll(&robot, now + 1000, &map, &sent, packet, sizeof packet, &n),
                  CPM_OK);
    EXPECT(n > 0); /* a keep-alive */
    EXPECT_STATUS(cpm_robot_link_receive(&robot, packet, n, &sent, &ev), CPM_E_LINK_WRONG_KIND);
    packet[3] ^= 0x10;
    cpm_received rc;
    EXPECT_STATUS(cpm_leader_link_receive(&leader, packet, n, &slot, changed, CPM_LINK_MAX_CELLS,
                                          reply, sizeof reply, &rc),
                  CPM_E_DECODE_CHECKSUM);
    EXPECT_STATUS(cpm_leader_link_receive(&leader, packet, n, &slot, changed, CPM_LINK_MAX_CELLS,
                                          reply, 16, &rc),
                  CPM_E_SIZE);
    EXPECT_STATUS(cpm_leader_link_forget(&leader), CPM_OK);
    printf("link: %u packets sent, a third lost, leader's copy equal to the map\n", sent_packets);
}

static int dump_pattern(void) {
    static float values[CPM_POLAROID_6500_10CM_ENTRIES];
    static cpm_pattern sop;
    cpm_fov sonar = cpm_fov_polaroid_6500();
    if (cpm_pattern_build(&sop, &sonar, 0.1f, 1, values, CPM_POLAROID_6500_10CM_ENTRIES) != CPM_OK)
        return 1;
    printf("/* @generated by `host_test dump-pattern`: the pattern (Eq. 1) of the paper's\n"
           " * sonar on 10 cm cells, oversampling 1, as float bits. */\n");
    printf("static const union {\n    uint32_t bits[%d];\n    float f[%d];\n} SOP_TABLE = {{\n",
           CPM_POLAROID_6500_10CM_ENTRIES, CPM_POLAROID_6500_10CM_ENTRIES);
    for (int k = 0; k < CPM_POLAROID_6500_10CM_ENTRIES; k++) {
        uint32_t b;
        memcpy(&b, &values[k], 4);
        printf("    0x%08xu,\n", (unsigned)b);
    }
    printf("}};\n#define SOP_VALUES (SOP_TABLE.f)\n");
    return 0;
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "script") == 0) return script_main(out) == CPM_OK ? 0 : 1;
    if (argc > 1 && strcmp(argv[1], "dump-pattern") == 0) return dump_pattern();
    EXPECT(strcmp(cpm_status_name(CPM_E_POSE_OFF_MAP), "CPM_E_POSE_OFF_MAP") == 0);
    EXPECT(strcmp(cpm_status_name(12345), "unknown") == 0);
    EXPECT(strcmp(cpm_status_name(CPM_E_UNREPRESENTABLE_CLAMP), "CPM_E_UNREPRESENTABLE_CLAMP") == 0);
    EXPECT(strcmp(cpm_status_name(CPM_E_CELL_OFF_WINDOW), "CPM_E_CELL_OFF_WINDOW") == 0);
    EXPECT(strcmp(cpm_status_name(CPM_E_NOT_PLACED), "CPM_E_NOT_PLACED") == 0);
    test_map_errors();
    test_updates();
    test_wire();
    test_link();
    printf("%s: %d checks, %d failed\n", failures ? "FAIL" : "ok", checks, failures);
    return failures ? 1 : 0;
}
