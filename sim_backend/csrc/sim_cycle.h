/* The simulated rig's SYNC cycle (SimRig._on_sync in C): the plant steps one period under the torques
 * the drives hold, then every node samples and answers with the SYNC's counter.
 *
 * Frames are appended in the order the Python appends them (the caller sorts each batch by id, the bus's
 * arbitration order), so the heartbeat counters advance in the same order too.
 */
#ifndef UARM_SIM_CYCLE_H
#define UARM_SIM_CYCLE_H

#include <stdint.h>

#include "daq_node.h"
#include "joint_node.h"
#include "rule_plant.h"

#define SIM_JOINTS 3
#define SIM_MAX_FRAMES 32 /* a SYNC answers with at most 3 x (FAULT + HEARTBEAT + ENC_STATE) + 2 + 4 */

struct sim_frame {
    uint32_t id;
    uint8_t len;
    uint8_t data[8];
};

struct sim_frames {
    int n;
    struct sim_frame f[SIM_MAX_FRAMES];
};

/* Where the DAQ's noise comes from and, optionally, who samples instead of the node (a calibration
 * fixture): both are the host program's (the Python glue's), so the firmware stays free of them. */
struct sim_io {
    void *ctx;
    const double *(*next_noise)(void *ctx); /* the 12 cells' noise of the next sample, or NULL: error */
    /* 1: sampled by the external chain; 0: the node samples; -1: error */
    int (*external_daq)(void *ctx, const double wrench[6], int32_t codes[6], uint8_t saturated[6]);
};

struct sim_rig {
    struct rule_params params;
    struct rule_plant plant;
    struct joint_node joints[SIM_JOINTS];
    struct daq_node daq;
    double period;
    int64_t syncs; /* SYNCs handled: simulated time is syncs x period */
    int last_counter; /* the last SYNC's counter, -1 before the first */
    int held;         /* a brake holds the arm at held_q1 */
    double held_q1;
    int64_t heartbeat_every;
    int count_bits;        /* ENC_STATE.count width */
    uint32_t detail_max;   /* FAULT.detail saturates here */
    uint8_t boot;          /* HEARTBEAT.boot: the nodes' power-ups, modulo 256 */
    struct sim_io io;
};

enum sim_status {
    SIM_OK = 0,
    SIM_PLANT = -1,  /* the plant left the rule's reach (plant.bad_q1) */
    SIM_NOISE = -2,  /* next_noise failed */
    SIM_DAQ = -3,    /* a force without an ADC code, or the external chain failed */
    SIM_ENCODER = -4 /* an angle without a count */
};

int sim_sync(struct sim_rig *r, uint8_t counter, struct sim_frames *out);
/* TORQUE_CMD: 1 if fresh (its counter is the last SYNC's), 0 if stale; each slot goes to its drive. */
int sim_torque(struct sim_rig *r, const struct uarm_torque_cmd_t *cmd);
void sim_heartbeat(struct sim_frames *out, uint8_t node_id, uint8_t state, uint8_t counter, uint8_t boot);

#endif
