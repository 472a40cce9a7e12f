# A fitted GP model of the interaction force g(d) that one source drone exerts on a receiver:
# one component of a GPForceModel (/gp/model), or a whole pair model on its own in bags of
# earlier versions. Input d = p_neighbour - p_self [m, world]; outputs are world-frame force
# components [N]. The predictive mean is mu(d) = output_mean_n + k(d, Z)^T weights.

std_msgs/Header header             # stamp: sim time of the fit; frame_id: "world"
uint32 version                     # increases by one on every refit; 0 = no model yet
string kernel                      # kernel name, e.g. "rational_quadratic", "squared_exponential"
string[] hyperparameter_names      # names of hyperparameters, e.g. ["variance", "alpha", "lengthscale_x", ...]
float64[] hyperparameters          # values in natural units (variance [N^2], lengthscales [m], alpha [-])
float64 noise_std_n                # observation noise standard deviation [N]
string approximation               # "exact", "dtc" or "fitc"
string[] outputs                   # learned force components, e.g. ["z"]
uint32 input_dim                   # dimension of d (3)
float64[] inducing_inputs_m        # row-major (M x input_dim) inducing (or training) inputs [m]
float64[] weights                  # row-major (M x len(outputs)) mean weights [N per unit kernel]
float64[] variance_matrix          # row-major (M x M) matrix V with var(d) = k(d,d) - k(d,Z)^T V k(d,Z) [1/N^2]; empty = no variance
float64[] output_mean_n            # constant prior mean per output [N]
uint32 n_samples                   # number of training samples used in the fit
string receiver_type               # vehicle type (params/vehicles.yaml) the force acts on; "*" or "" = any
string source_type                 # vehicle type of the neighbour that causes it; "*" or "" = any
