/*
 * mbcdr_protocol.h - the mbcdr-pin device protocol, version 1, for firmware authors.
 *
 * Two UDP datagrams, little-endian, no padding (every byte is defined in
 * docs/protocol.md of mbcdr-pin; tests/test_protocol.py compiles this header and checks
 * it against the Python definition byte for byte):
 *
 *   sensor  (device -> controller): header, m x mbcdr_sensor_winch_t,  uint32 CRC-32
 *   command (controller -> device): header, m x mbcdr_command_winch_t, uint32 CRC-32
 *
 * The CRC-32 is the ISO-HDLC / IEEE 802.3 one (zlib's crc32, Ethernet's): polynomial
 * 0x04C11DB7 reflected (0xEDB88320), initial value 0xFFFFFFFF, final XOR 0xFFFFFFFF,
 * over every byte of the datagram before the CRC field. mbcdr_crc32("123456789", 9) is
 * 0xCBF43926.
 *
 * The structs are packed (no padding) and match the wire on a little-endian target
 * (x86, Arm Cortex-A/M, RISC-V). Read and write their members by value or with memcpy;
 * do not take the address of a member (it may be misaligned).
 *
 * Per-winch field names follow ros2_control's interfaces: position [rad], velocity
 * [rad/s], effort [N m].
 */
#ifndef MBCDR_PROTOCOL_H
#define MBCDR_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__)
#if __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "mbcdr_protocol.h: the structs match the wire on little-endian targets only"
#endif
#endif

#ifdef __cplusplus
#define MBCDR_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
extern "C" {
#else
#define MBCDR_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif

#define MBCDR_MAGIC 0x5244434Du /* bytes 4d 43 44 52: "MCDR" */
#define MBCDR_VERSION 1u
#define MBCDR_MAX_WINCHES 32u

/* byte 5: which message */
#define MBCDR_KIND_SENSOR 1u
#define MBCDR_KIND_COMMAND 2u

/* byte 7: the mode (a command carries RUN, HOLD, PROTECTIVE_STOP or ESTOP) */
#define MBCDR_MODE_IDLE 0u            /* device only: motors off, brakes on */
#define MBCDR_MODE_RUN 1u             /* apply the commanded efforts */
#define MBCDR_MODE_HOLD 2u            /* hold every winch where it is; efforts ignored */
#define MBCDR_MODE_PROTECTIVE_STOP 3u /* controlled stop by the device, latched */
#define MBCDR_MODE_ESTOP 4u           /* torque off at once, brakes on, latched */

/* sensor header bytes 12-15: the device's status bits (others must be zero) */
#define MBCDR_DEVICE_WATCHDOG (1u << 0)
#define MBCDR_DEVICE_BRAKE (1u << 1)
#define MBCDR_DEVICE_ESTOP_INPUT (1u << 2)
#define MBCDR_DEVICE_DRIVE_FAULT (1u << 3)
#define MBCDR_DEVICE_COMMAND_REJECTED (1u << 4)
#define MBCDR_DEVICE_BITS 0x1Fu

/* per-winch record bytes 32-35: a winch's status bits (others must be zero) */
#define MBCDR_WINCH_ENCODER_FAULT (1u << 0)
#define MBCDR_WINCH_LOAD_CELL_FAULT (1u << 1)
#define MBCDR_WINCH_SATURATED (1u << 2)
#define MBCDR_WINCH_BRAKE (1u << 3)
#define MBCDR_WINCH_DRIVE_FAULT (1u << 4)
#define MBCDR_WINCH_BITS 0x1Fu

#pragma pack(push, 1)

/* The header of both messages (24 bytes). */
typedef struct {
    uint32_t magic;    /*  0: MBCDR_MAGIC */
    uint8_t version;   /*  4: MBCDR_VERSION */
    uint8_t kind;      /*  5: MBCDR_KIND_SENSOR */
    uint8_t m;         /*  6: number of winches, 1..MBCDR_MAX_WINCHES */
    uint8_t mode;      /*  7: the mode the device is in (MBCDR_MODE_*) */
    uint32_t seq;      /*  8: sequence number, +1 per datagram, wraps */
    uint32_t status;   /* 12: MBCDR_DEVICE_* bits */
    uint64_t stamp_ns; /* 16: the device's monotonic clock at sampling [ns] */
} mbcdr_sensor_header_t;

/* One winch of a sensor datagram (40 bytes). */
typedef struct {
    double position;   /*  0: encoder angle [rad] */
    double velocity;   /*  8: angular velocity [rad/s] */
    double effort;     /* 16: motor torque applied [N m] */
    double tension;    /* 24: load-cell tension [N] */
    uint32_t status;   /* 32: MBCDR_WINCH_* bits */
    uint32_t applied;  /* 36: seq of the command held over the last tick, 0: none yet */
} mbcdr_sensor_winch_t;

/* The header of a command datagram (24 bytes). */
typedef struct {
    uint32_t magic;    /*  0: MBCDR_MAGIC */
    uint8_t version;   /*  4: MBCDR_VERSION */
    uint8_t kind;      /*  5: MBCDR_KIND_COMMAND */
    uint8_t m;         /*  6: number of winches, 1..MBCDR_MAX_WINCHES */
    uint8_t mode;      /*  7: the mode asked for (MBCDR_MODE_RUN ... ESTOP) */
    uint32_t seq;      /*  8: sequence number, +1 per datagram, wraps */
    uint32_t ack;      /* 12: seq of the last sensor datagram the controller accepted */
    uint64_t stamp_ns; /* 16: the controller's monotonic clock at sending [ns] */
} mbcdr_command_header_t;

/* One winch of a command datagram (8 bytes). */
typedef struct {
    double effort; /* 0: motor torque command [N m] */
} mbcdr_command_winch_t;

#pragma pack(pop)

/* A whole datagram for a robot of M winches, e.g. MBCDR_SENSOR_DATAGRAM(leg_sensor_t, 4);
 * send sizeof(name) bytes (== MBCDR_SENSOR_SIZE(M)). The records are packed (alignment
 * 1) and the CRC falls on a multiple of 4, so these structs have no padding either. */
#define MBCDR_SENSOR_DATAGRAM(name, M)                                                     \
    typedef struct {                                                                       \
        mbcdr_sensor_header_t header;                                                      \
        mbcdr_sensor_winch_t winch[M];                                                     \
        uint32_t crc;                                                                      \
    } name
#define MBCDR_COMMAND_DATAGRAM(name, M)                                                    \
    typedef struct {                                                                       \
        mbcdr_command_header_t header;                                                     \
        mbcdr_command_winch_t winch[M];                                                    \
        uint32_t crc;                                                                      \
    } name

#define MBCDR_HEADER_SIZE 24u
#define MBCDR_CRC_SIZE 4u
#define MBCDR_SENSOR_SIZE(m) (MBCDR_HEADER_SIZE + 40u * (m) + MBCDR_CRC_SIZE)
#define MBCDR_COMMAND_SIZE(m) (MBCDR_HEADER_SIZE + 8u * (m) + MBCDR_CRC_SIZE)

MBCDR_STATIC_ASSERT(sizeof(mbcdr_sensor_header_t) == 24, "sensor header size");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, version) == 4, "version offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, kind) == 5, "kind offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, m) == 6, "m offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, mode) == 7, "mode offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, seq) == 8, "seq offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, status) == 12, "status offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_header_t, stamp_ns) == 16, "stamp offset");
MBCDR_STATIC_ASSERT(sizeof(mbcdr_sensor_winch_t) == 40, "sensor winch size");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_winch_t, velocity) == 8, "velocity offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_winch_t, effort) == 16, "effort offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_winch_t, tension) == 24, "tension offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_winch_t, status) == 32, "status offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_sensor_winch_t, applied) == 36, "applied offset");
MBCDR_STATIC_ASSERT(sizeof(mbcdr_command_header_t) == 24, "command header size");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_command_header_t, ack) == 12, "ack offset");
MBCDR_STATIC_ASSERT(offsetof(mbcdr_command_header_t, stamp_ns) == 16, "stamp offset");
MBCDR_STATIC_ASSERT(sizeof(mbcdr_command_winch_t) == 8, "command winch size");
MBCDR_STATIC_ASSERT(sizeof(double) == 8, "double must be IEEE 754 binary64");

/* CRC-32 (ISO-HDLC) of n bytes, bit by bit (a 256-entry table is faster on a target). */
static inline uint32_t mbcdr_crc32(const void *data, size_t n)
{
    const uint8_t *p = (const uint8_t *)data;
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) {
        crc ^= p[i];
        for (int k = 0; k < 8; ++k) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

/* Write the CRC of the first size - 4 bytes of a datagram into its last 4 bytes. */
static inline void mbcdr_seal(void *datagram, size_t size)
{
    uint8_t *p = (uint8_t *)datagram;
    uint32_t crc = mbcdr_crc32(p, size - MBCDR_CRC_SIZE);
    for (int k = 0; k < 4; ++k) {
        p[size - MBCDR_CRC_SIZE + (size_t)k] = (uint8_t)(crc >> (8 * k));
    }
}

/* 1 if the last 4 bytes of a datagram are the CRC of the others, else 0. */
static inline int mbcdr_crc_ok(const void *datagram, size_t size)
{
    const uint8_t *p = (const uint8_t *)datagram;
    if (size < MBCDR_HEADER_SIZE + MBCDR_CRC_SIZE) {
        return 0;
    }
    uint32_t stored = 0;
    for (int k = 0; k < 4; ++k) {
        stored |= (uint32_t)p[size - MBCDR_CRC_SIZE + (size_t)k] << (8 * k);
    }
    return stored == mbcdr_crc32(p, size - MBCDR_CRC_SIZE);
}

#ifdef __cplusplus
}
#endif

#endif /* MBCDR_PROTOCOL_H */
