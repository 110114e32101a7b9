// The SLCAN line's USART, Usart = BasicUsart<1024> (usart.hpp; the members in usart_impl.hpp),
// compiled once here: the images call it out of line. Other ring sizes are instantiated where
// they are used (the telemetry line's, firmware/board/telemetry.hpp).
#include "fsmc/hal/stm32f4/usart.hpp"

namespace fsmc::hal::stm32f4 {

template class BasicUsart<1024>;

}  // namespace fsmc::hal::stm32f4
