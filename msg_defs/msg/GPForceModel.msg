# The interaction-force model of a swarm (gp_force_estimator -> linearizer, /gp/model,
# transient_local): the force on drone i is f_i = sum over its neighbours j of
# g_(type i, type j)(p_j - p_i) [N, world], one GP component per (receiver type, source type)
# pair; a component typed "*" matches any type. A pair model is one ("*", "*") component.

std_msgs/Header header             # stamp: sim time of the fit; frame_id: "world"
uint32 version                     # increases by one on every refit; 0 = no model yet
uint32 n_samples                   # number of training rows used in the fit
GPModel[] components               # one per (receiver_type, source_type), no pair twice
