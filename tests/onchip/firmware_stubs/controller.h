/* Stand-in for crazyflie-firmware src/modules/interface/controller/controller.h (main, 2026-08):
 * only the out-of-tree declarations, exactly as issue 14 quotes them. */
#ifndef CONTROLLER_H_
#define CONTROLLER_H_
#include <stdbool.h>
#include "stabilizer_types.h"
void controllerOutOfTreeInit(void);
bool controllerOutOfTreeTest(void);
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep);
#endif
