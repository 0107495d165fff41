/* One joint node's firmware: a motor driver with brake and watchdog, reading its quadrature encoder.
 *
 * The reference a lab ports to its drive's microcontroller (docs/simulator.md, "The nodes' behaviour";
 * the readable Python twin is sim_backend/nodes/joint.py). Hardware-free: the caller feeds it the bus's
 * decoded commands and the shaft angle, and turns its answers into frames with the generated codec.
 *
 *   boot -> ready          at power-up and after NMT reset (a heartbeat for each state)
 *   ready -> operational   NMT enable (the brake stays as it is: brake_off releases it)
 *   operational -> ready   NMT disable (zero torque)
 *   any -> fault           the watchdog (or an external fault): zero torque, brake on, FAULT frame
 *   fault -> ready         NMT clear_fault or reset (still disabled, brake on)
 *
 * A TORQUE_CMD slot is applied only in operational with the brake released and the command's counter
 * equal to the last SYNC's. The watchdog counts SYNC periods without a valid command while the drive
 * could move the arm, and trips at watchdog_periods.
 */
#ifndef UARM_JOINT_NODE_H
#define UARM_JOINT_NODE_H

#include <stdint.h>

#include "uarm.h"

/* HEARTBEAT.state / FAULT.node_state, FAULT.fault_code and NMT.command: the catalogue's VAL_ tables */
#define NODE_BOOT UARM_HEARTBEAT_STATE_BOOT_CHOICE
#define NODE_READY UARM_HEARTBEAT_STATE_READY_CHOICE
#define NODE_OPERATIONAL UARM_HEARTBEAT_STATE_OPERATIONAL_CHOICE
#define NODE_FAULT UARM_HEARTBEAT_STATE_FAULT_CHOICE
#define FAULT_NONE UARM_FAULT_FAULT_CODE_NONE_CHOICE
#define FAULT_WATCHDOG UARM_FAULT_FAULT_CODE_WATCHDOG_CHOICE
#define NMT_ENABLE UARM_NMT_COMMAND_ENABLE_CHOICE
#define NMT_DISABLE UARM_NMT_COMMAND_DISABLE_CHOICE
#define NMT_BRAKE_ON UARM_NMT_COMMAND_BRAKE_ON_CHOICE
#define NMT_BRAKE_OFF UARM_NMT_COMMAND_BRAKE_OFF_CHOICE
#define NMT_RESET UARM_NMT_COMMAND_RESET_CHOICE
#define NMT_CLEAR_FAULT UARM_NMT_COMMAND_CLEAR_FAULT_CHOICE

struct joint_config {
    uint8_t node_id;
    double rad_per_count; /* 2 pi / counts per joint revolution */
    int sign;             /* +1 or -1: the encoder's direction */
    double zero_offset;   /* rad at count 0 */
    double torque_limit;  /* N.m: the drive saturates here */
    int64_t watchdog_periods;
};

struct joint_counters { /* what a drive counts; a firmware would expose it in a diagnostic frame */
    int64_t applied, stale, refused, clamped, watchdog_trips, nmt_refused;
};

struct joint_node {
    struct joint_config cfg;
    uint8_t state;
    uint8_t enabled, brake, watchdog_tripped;
    uint8_t fault_code;
    double torque; /* N.m held until the next valid command */
    int64_t periods_without_command;
    uint8_t heartbeat_counter; /* HEARTBEAT.counter: 8 bits, wraps at 256 */
    struct joint_counters counters;
};

void joint_init(struct joint_node *j, const struct joint_config *cfg);
/* Power-up or NMT reset: fills the states to announce (boot, ready), returns how many. */
int joint_boot(struct joint_node *j, uint8_t states[2]);
/* One NMT command for this node: the states to announce (0 or 1; 2 for reset). */
int joint_nmt(struct joint_node *j, uint8_t command, uint8_t states[2]);
/* One TORQUE_CMD slot; fresh = its counter is the last SYNC's. */
void joint_command(struct joint_node *j, double torque, int fresh);
void joint_trip(struct joint_node *j, uint8_t code);
/* One SYNC period has passed: 1 if the watchdog trips now (then send FAULT and HEARTBEAT(fault)). */
int joint_tick(struct joint_node *j);
int joint_drives(const struct joint_node *j);
/* The decoder's count at angle q: the edge below, not rounded. -1 if q is not a finite angle. */
int joint_counts(const struct joint_node *j, double q, int64_t *counts);
/* ENC_STATE for this SYNC (count_bits: the width of its count field, two's complement). */
void joint_enc_state(const struct joint_node *j, int64_t counts, int count_bits, uint8_t sync_counter,
                     struct uarm_enc_state_t *msg);
uint8_t joint_next_heartbeat_counter(struct joint_node *j);

#endif
