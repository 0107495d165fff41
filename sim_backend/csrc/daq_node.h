/* The DAQ node's firmware: the force sensor's 12 load cells -> 6 INAs -> 6 ADC channels (Section 6).
 *
 * The readable twin is sim_backend/nodes/daq.py. On the rig the ADC does the measuring; in the
 * simulation the chain runs backwards from the plant's wrench W: the six differential forces are
 * F = A W (A = inv(N) of eqs. (15)-(26), with the sensor's true gain errors and cross-talk), each pair's
 * cells carry preload +- F/2 plus a fixed offset and white noise and read only 0..cell_range, the INA
 * forms k F_A - k F_B and the ADC rounds to the nearest code (half to even) within its rails.
 * NMT enable/disable/reset change the node's state only; it samples at every SYNC.
 */
#ifndef UARM_DAQ_NODE_H
#define UARM_DAQ_NODE_H

#include <stdint.h>

#include "uarm.h"

#define DAQ_CHANNELS 6

struct daq_config {
    uint8_t node_id;
    double forward[DAQ_CHANNELS][DAQ_CHANNELS]; /* F = forward W */
    double offset_a[DAQ_CHANNELS], offset_b[DAQ_CHANNELS]; /* N, each cell's fixed offset */
    double preload, cell_range;                             /* N */
    double newton_per_count;                                /* N of differential force per ADC code */
    int32_t min_code, max_code;                             /* the ADC's rails */
};

struct daq_node {
    struct daq_config cfg;
    uint8_t state;
    uint8_t heartbeat_counter;
    int64_t nmt_refused;
};

void daq_init(struct daq_node *d, const struct daq_config *cfg);
int daq_boot(struct daq_node *d, uint8_t states[2]);
int daq_nmt(struct daq_node *d, uint8_t command, uint8_t states[2]);
/* One sample of wrench W (N, N.m) with the 12 cells' noise (A cells, then B cells): codes and saturation
 * flags. -1 if a force is not finite (no ADC code for it). */
int daq_sample(const struct daq_node *d, const double wrench[6], const double noise[12],
               int32_t codes[DAQ_CHANNELS], uint8_t saturated[DAQ_CHANNELS]);
void daq_frames(const struct daq_node *d, const int32_t codes[DAQ_CHANNELS],
                const uint8_t saturated[DAQ_CHANNELS], uint8_t sync_counter, struct uarm_daq_a_t *a,
                struct uarm_daq_b_t *b);
uint8_t daq_next_heartbeat_counter(struct daq_node *d);

#endif
