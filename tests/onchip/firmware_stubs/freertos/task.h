/* Stand-in: lingp_link.c uses no FreeRTOS declaration directly. */
