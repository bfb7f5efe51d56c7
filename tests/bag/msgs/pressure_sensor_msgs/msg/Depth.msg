std_msgs/Header header
float64 depth
float64 variance
