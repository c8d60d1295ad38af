// A scripted OpenIGTLink test server (messages packed with the OpenIGTLink
// library). It listens on 127.0.0.1 only (igtl::ServerSocket binds every
// interface, so the listening socket is opened here), prints "PORT <n>" on
// stdout, then serves one script per accepted connection. Tests start it and
// kill it by its pid.
//
//   LapNavIgtlTestServer [--port N] STEP... [--next STEP...]...
// Steps, run in order on one connection (--next starts the next connection's):
//   transform NAME X            a TRANSFORM: identity rotation, translation (X, 0, 0)
//   rotated NAME                a TRANSFORM with a known rotation (90 deg about z) and translation (1, 2, 3)
//   position NAME               a POSITION: (4, 5, 6), quaternion 90 deg about x
//   tdata A B                   a TDATA with elements A (translation 7,0,0) and B (8,0,0)
//   string NAME TEXT            a STRING
//   timestamp SECONDS           the time stamp of the following messages (default: now)
//   badcrc NAME X               a TRANSFORM whose CRC is wrong
//   badsize NAME                a TRANSFORM whose body is 40 bytes (CRC right)
//   unknown                     an "LAPNAV_TEST" message with a 100-byte body
//   oversized                   a TRANSFORM header declaring a 2^40-byte body
//   garbage                     58 bytes of binary garbage as a header
//   half NAME                   the first half of a TRANSFORM, then nothing
//   stream NAME N RATE          N TRANSFORMs with translation (i, 0, 0) at RATE Hz
//   v2transform NAME X STATUS   a version-2 (protocol v3) TRANSFORM with metadata TransformStatus=STATUS
//   hold                        keep the connection open until the peer closes
//   sleep SECONDS
// After the last script the server keeps accepting and holds each connection.
#include <igtlMessageHeader.h>
#include <igtlOSUtil.h>
#include <igtlPositionMessage.h>
#include <igtlStringMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>
#include <igtl_util.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace
{
bool SendAll(int fd, const void* data, std::size_t size)
{
  const char* p = static_cast<const char*>(data);
  while (size > 0)
  {
    const ssize_t sent = ::send(fd, p, size, MSG_NOSIGNAL);
    if (sent <= 0)
    {
      return false;
    }
    p += sent;
    size -= static_cast<std::size_t>(sent);
  }
  return true;
}

/// A fixed-width, NUL-padded header field (no terminator when it is full, as the protocol allows).
template <std::size_t N>
void CopyField(char (&field)[N], const std::string& text)
{
  std::memset(field, 0, N);
  std::memcpy(field, text.data(), std::min(N, text.size()));
}

struct Sender
{
  int Fd = -1;
  double Timestamp = -1.0; ///< < 0: now

  void Stamp(igtl::MessageBase* message) const
  {
    igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
    if (this->Timestamp < 0)
    {
      stamp->GetTime();
    }
    else
    {
      stamp->SetTime(this->Timestamp);
    }
    message->SetTimeStamp(stamp);
  }

  igtl::TransformMessage::Pointer Transform(const std::string& name, double x) const
  {
    igtl::TransformMessage::Pointer message = igtl::TransformMessage::New();
    message->SetDeviceName(name.c_str());
    igtl::Matrix4x4 m;
    igtl::IdentityMatrix(m);
    m[0][3] = static_cast<float>(x);
    message->SetMatrix(m);
    this->Stamp(message);
    message->Pack();
    return message;
  }

  bool Send(igtl::MessageBase* message) const
  {
    return SendAll(this->Fd, message->GetPackPointer(), static_cast<std::size_t>(message->GetPackSize()));
  }
};

void Hold(int fd)
{
  char buffer[256];
  while (::recv(fd, buffer, sizeof(buffer), 0) > 0)
  {
  }
}

/// Runs one script; false when the peer went away.
bool RunScript(int fd, const std::vector<std::string>& script)
{
  Sender sender;
  sender.Fd = fd;
  std::size_t i = 0;
  auto next = [&]() -> std::string {
    if (i >= script.size())
    {
      std::fprintf(stderr, "LapNavIgtlTestServer: a step lacks an argument\n");
      std::exit(2);
    }
    return script[i++];
  };
  while (i < script.size())
  {
    const std::string step = next();
    bool ok = true;
    if (step == "transform")
    {
      const std::string name = next();
      ok = sender.Send(sender.Transform(name, std::atof(next().c_str())));
    }
    else if (step == "rotated")
    {
      igtl::TransformMessage::Pointer message = igtl::TransformMessage::New();
      message->SetDeviceName(next().c_str());
      igtl::Matrix4x4 m;
      igtl::IdentityMatrix(m);
      m[0][0] = 0;
      m[0][1] = -1;
      m[1][0] = 1;
      m[1][1] = 0;
      m[0][3] = 1;
      m[1][3] = 2;
      m[2][3] = 3;
      message->SetMatrix(m);
      sender.Stamp(message);
      message->Pack();
      ok = sender.Send(message);
    }
    else if (step == "position")
    {
      igtl::PositionMessage::Pointer message = igtl::PositionMessage::New();
      message->SetDeviceName(next().c_str());
      message->SetPackType(igtl::PositionMessage::ALL);
      message->SetPosition(4.0f, 5.0f, 6.0f);
      const float half = static_cast<float>(std::sqrt(0.5));
      message->SetQuaternion(half, 0.0f, 0.0f, half); // (x, y, z, w): 90 deg about x
      sender.Stamp(message);
      message->Pack();
      ok = sender.Send(message);
    }
    else if (step == "tdata")
    {
      igtl::TrackingDataMessage::Pointer message = igtl::TrackingDataMessage::New();
      message->SetDeviceName("TrackerData");
      for (int k = 0; k < 2; ++k)
      {
        igtl::TrackingDataElement::Pointer element = igtl::TrackingDataElement::New();
        element->SetName(next().c_str());
        element->SetType(igtl::TrackingDataElement::TYPE_6D);
        igtl::Matrix4x4 m;
        igtl::IdentityMatrix(m);
        m[0][3] = 7.0f + static_cast<float>(k);
        element->SetMatrix(m);
        message->AddTrackingDataElement(element);
      }
      sender.Stamp(message);
      message->Pack();
      ok = sender.Send(message);
    }
    else if (step == "string")
    {
      igtl::StringMessage::Pointer message = igtl::StringMessage::New();
      message->SetDeviceName(next().c_str());
      message->SetString(next().c_str());
      sender.Stamp(message);
      message->Pack();
      ok = sender.Send(message);
    }
    else if (step == "timestamp")
    {
      sender.Timestamp = std::atof(next().c_str());
    }
    else if (step == "badcrc")
    {
      const std::string name = next();
      igtl::TransformMessage::Pointer message = sender.Transform(name, std::atof(next().c_str()));
      unsigned char* bytes = static_cast<unsigned char*>(message->GetPackPointer());
      bytes[IGTL_HEADER_SIZE - 1] ^= 0x5a; // the CRC's last byte
      ok = sender.Send(message);
    }
    else if (step == "badsize")
    {
      // A 40-byte TRANSFORM body with a correct CRC: the layout is wrong, not the bytes.
      unsigned char body[40] = {};
      igtl_header header{};
      header.version = 1;
      CopyField(header.name, "TRANSFORM");
      const std::string name = next();
      CopyField(header.device_name, name);
      header.timestamp = 0;
      header.body_size = sizeof(body);
      header.crc = crc64(body, sizeof(body), 0ULL);
      igtl_header_convert_byte_order(&header);
      ok = SendAll(fd, &header, IGTL_HEADER_SIZE) && SendAll(fd, body, sizeof(body));
    }
    else if (step == "unknown")
    {
      unsigned char body[100];
      for (int k = 0; k < 100; ++k)
      {
        body[k] = static_cast<unsigned char>(k * 7);
      }
      igtl_header header{};
      header.version = 1;
      CopyField(header.name, "LAPNAV_TEST");
      CopyField(header.device_name, "Unknown");
      header.body_size = sizeof(body);
      header.crc = crc64(body, sizeof(body), 0ULL);
      igtl_header_convert_byte_order(&header);
      ok = SendAll(fd, &header, IGTL_HEADER_SIZE) && SendAll(fd, body, sizeof(body));
    }
    else if (step == "oversized")
    {
      igtl_header header{};
      header.version = 1;
      CopyField(header.name, "TRANSFORM");
      CopyField(header.device_name, "Huge");
      header.body_size = 1ULL << 40;
      igtl_header_convert_byte_order(&header);
      ok = SendAll(fd, &header, IGTL_HEADER_SIZE);
    }
    else if (step == "garbage")
    {
      unsigned char bytes[IGTL_HEADER_SIZE];
      for (int k = 0; k < IGTL_HEADER_SIZE; ++k)
      {
        bytes[k] = static_cast<unsigned char>(0x80 + (k * 13) % 127);
      }
      ok = SendAll(fd, bytes, sizeof(bytes));
    }
    else if (step == "half")
    {
      igtl::TransformMessage::Pointer message = sender.Transform(next(), 1.0);
      ok = SendAll(fd, message->GetPackPointer(), static_cast<std::size_t>(message->GetPackSize() / 2));
    }
    else if (step == "stream")
    {
      const std::string name = next();
      const int count = std::atoi(next().c_str());
      const double rate = std::atof(next().c_str());
      const auto start = std::chrono::steady_clock::now();
      for (int k = 0; k < count && ok; ++k)
      {
        std::this_thread::sleep_until(start + std::chrono::duration<double>(k / rate));
        ok = sender.Send(sender.Transform(name, k));
      }
    }
    else if (step == "v2transform")
    {
      const std::string name = next();
      igtl::TransformMessage::Pointer v1 = sender.Transform(name, std::atof(next().c_str()));
      const std::string key = "TransformStatus";
      const std::string value = next();
      std::vector<unsigned char> body;
      auto put16 = [&](unsigned v) { body.push_back(static_cast<unsigned char>(v >> 8)); body.push_back(static_cast<unsigned char>(v)); };
      auto put32 = [&](unsigned v) { put16(v >> 16); put16(v & 0xffff); };
      const unsigned metaHeaderSize = 2 + 8;
      const unsigned metaSize = static_cast<unsigned>(key.size() + value.size());
      put16(12);             // extended header size
      put16(metaHeaderSize); // metadata header size
      put32(metaSize);       // metadata size
      put32(42);             // message id
      const unsigned char* content = static_cast<const unsigned char*>(v1->GetPackBodyPointer());
      body.insert(body.end(), content, content + v1->GetPackBodySize());
      put16(1);                                    // one entry
      put16(static_cast<unsigned>(key.size()));    // key size
      put16(3);                                    // value encoding: US-ASCII
      put32(static_cast<unsigned>(value.size()));  // value size
      body.insert(body.end(), key.begin(), key.end());
      body.insert(body.end(), value.begin(), value.end());
      igtl_header header;
      std::memcpy(&header, v1->GetPackPointer(), IGTL_HEADER_SIZE);
      igtl_header_convert_byte_order(&header);
      header.version = 2;
      header.body_size = body.size();
      header.crc = crc64(body.data(), body.size(), 0ULL);
      igtl_header_convert_byte_order(&header);
      ok = SendAll(fd, &header, IGTL_HEADER_SIZE) && SendAll(fd, body.data(), body.size());
    }
    else if (step == "hold")
    {
      Hold(fd);
      return false;
    }
    else if (step == "sleep")
    {
      std::this_thread::sleep_for(std::chrono::duration<double>(std::atof(next().c_str())));
    }
    else
    {
      std::fprintf(stderr, "LapNavIgtlTestServer: unknown step '%s'\n", step.c_str());
      std::exit(2);
    }
    if (!ok)
    {
      return false;
    }
  }
  return true;
}
} // namespace

int main(int argc, char** argv)
{
  ::signal(SIGPIPE, SIG_IGN);
  int port = 0;
  std::vector<std::vector<std::string>> scripts(1);
  for (int i = 1; i < argc; ++i)
  {
    const std::string arg = argv[i];
    if (arg == "--port" && i + 1 < argc)
    {
      port = std::atoi(argv[++i]);
    }
    else if (arg == "--next")
    {
      scripts.emplace_back();
    }
    else
    {
      scripts.back().push_back(arg);
    }
  }

  const int listener = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const int one = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(static_cast<uint16_t>(port));
  if (::bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 || ::listen(listener, 4) != 0)
  {
    std::fprintf(stderr, "LapNavIgtlTestServer: cannot listen on 127.0.0.1:%d: %s\n", port, std::strerror(errno));
    return 1;
  }
  socklen_t length = sizeof(address);
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length);
  std::printf("PORT %d\n", ntohs(address.sin_port));
  std::fflush(stdout);

  for (std::size_t connection = 0;; ++connection)
  {
    const int fd = ::accept(listener, nullptr, nullptr);
    if (fd < 0)
    {
      continue;
    }
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    if (connection < scripts.size())
    {
      RunScript(fd, scripts[connection]);
      if (connection + 1 == scripts.size())
      {
        Hold(fd);
      }
    }
    else
    {
      Hold(fd);
    }
    ::close(fd);
  }
}
