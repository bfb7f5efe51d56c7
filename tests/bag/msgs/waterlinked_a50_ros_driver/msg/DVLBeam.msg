#Transducer ID
int64 id
#Velocity reported by transducer
float64 velocity
#Distance value
float64 distance
#RSSI
float64 rssi
#NSD
float64 nsd
#Report if beam is locked on and providing reliable data
bool valid
