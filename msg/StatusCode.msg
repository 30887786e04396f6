# Status codes of every service answer (same numbers as the core's ErrorCode).
uint8 OK=0
uint8 INVALID_ARGUMENT=1
uint8 FILE_NOT_FOUND=2
uint8 ACCESS_DENIED=3
uint8 PARSE_ERROR=4
uint8 MESH_DEFECT=5
uint8 LIMIT_EXCEEDED=6
uint8 NUMERICAL_ERROR=7
uint8 BUSY=8
uint8 CONFIG_ERROR=9
uint8 NOT_FOUND=10
uint8 CANCELLED=11
uint8 INTERNAL=255
uint8 code
string message
