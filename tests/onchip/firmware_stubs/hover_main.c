/* Host check of controller_lingp.c: at hover on the setpoint, with no neighbour, the command is
 * the hover force in every motor. Prints the four normalized forces and the control mode. */
#include <stdio.h>
#include <string.h>
#include "controller.h"
#include "lingp_link.h"

bool lingpLinkLatest(lingp_link_msg_t *out) { memset(out, 0, sizeof *out); return false; }

int main(void)
{
    control_t control;
    setpoint_t sp;
    sensorData_t sensors;
    state_t state;
    memset(&sp, 0, sizeof sp);
    memset(&sensors, 0, sizeof sensors);
    memset(&state, 0, sizeof state);
    sp.position.z = 1.0f;
    state.position.z = 1.0f;
    controllerOutOfTreeInit();
    for (stabilizerStep_t tick = 0; tick < 50; ++tick) {
        controllerOutOfTree(&control, &sp, &sensors, &state, tick);
    }
    printf("%d %.6f %.6f %.6f %.6f\n", (int)control.controlMode, control.normalizedForces[0],
           control.normalizedForces[1], control.normalizedForces[2], control.normalizedForces[3]);
    return controllerOutOfTreeTest() ? 0 : 1;
}
