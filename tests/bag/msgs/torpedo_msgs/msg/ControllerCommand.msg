std_msgs/Header header
float64[4] fin
int64 thruster
