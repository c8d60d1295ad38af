// OpenIGTLink client: POSIX sockets for the transport (so Stop() and connect
// time-outs never wait on a blocking call) and the OpenIGTLink library for the
// header layout, CRC-64 and message bodies (openigtlink.org protocol v1-v3).
#include "OpenIGTLinkClient.h"

#include <igtlMessageHeader.h>
#include <igtlPositionMessage.h>
#include <igtlStringMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>
#include <igtl_tdata.h>
#include <igtl_transform.h>
#include <igtl_util.h>

#include <Eigen/Geometry>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace lapnav
{
namespace tracking
{
double SystemTimeNow()
{
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string ToString(ConnectionState state)
{
  switch (state)
  {
    case ConnectionState::Stopped:
      return "stopped";
    case ConnectionState::Connecting:
      return "connecting";
    case ConnectionState::Connected:
      return "connected";
    case ConnectionState::WaitingToReconnect:
      return "waiting to reconnect";
    case ConnectionState::Failed:
      return "failed";
  }
  return "unknown";
}

namespace
{
constexpr int PollMilliseconds = 50;

enum class ReadResult
{
  Ok,
  Closed,
  Stopped,
  Error,
};

/// "StylusToTrackerTransform" and "StylusToTracker" name the same PLUS
/// transform; the pose cache uses the short form PLUS's sequence files use.
std::string TransformName(const std::string& deviceName)
{
  const std::string suffix = "Transform";
  if (deviceName.size() > suffix.size() && deviceName.find("To") != std::string::npos &&
    deviceName.compare(deviceName.size() - suffix.size(), suffix.size(), suffix) == 0)
  {
    return deviceName.substr(0, deviceName.size() - suffix.size());
  }
  return deviceName;
}

/// Up to the first NUL; false when a character before it is not printable
/// ASCII (a desynchronised or corrupt stream).
bool FixedString(const char* data, std::size_t size, std::string& text)
{
  text.clear();
  for (std::size_t i = 0; i < size && data[i] != '\0'; ++i)
  {
    const unsigned char c = static_cast<unsigned char>(data[i]);
    if (c < 0x20 || c > 0x7e)
    {
      return false;
    }
    text.push_back(data[i]);
  }
  return true;
}

std::uint16_t BigEndian16(const unsigned char* p)
{
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

std::uint32_t BigEndian32(const unsigned char* p)
{
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
    (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

Eigen::Matrix4d FromIgtl(igtl::Matrix4x4& m)
{
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      matrix(r, c) = m[r][c];
    }
  }
  return matrix;
}

bool AllFinite(const Eigen::Matrix4d& m)
{
  return m.allFinite();
}
} // namespace

struct OpenIGTLinkClient::Internals
{
  OpenIGTLinkClientOptions Options;

  mutable std::mutex Mutex;
  std::map<std::string, ToolPose> Latest;
  std::deque<ReceivedMessage> Queue;
  std::deque<double> Latencies;
  double LatencySum = 0.0;
  OpenIGTLinkStatistics Stats;
  std::string LastError;
  ConnectionState State = ConnectionState::Stopped;

  std::thread Thread;
  std::atomic<bool> StopRequested{ false };
  std::condition_variable StopSignal;
  int Socket = -1;

  void SetState(ConnectionState state)
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    this->State = state;
  }
  void SetError(const std::string& error)
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    this->LastError = error;
  }
  template <typename F>
  void Count(F&& update)
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    update(this->Stats);
  }

  /// Sleeps up to `seconds`, waking at once on Stop(); false when stopping.
  bool Wait(double seconds)
  {
    std::unique_lock<std::mutex> lock(this->Mutex);
    return !this->StopSignal.wait_for(lock, std::chrono::duration<double>(seconds),
      [this] { return this->StopRequested.load(); });
  }

  void CloseSocket()
  {
    if (this->Socket >= 0)
    {
      ::close(this->Socket);
      this->Socket = -1;
    }
  }

  /// Non-blocking connect with a time-out; sets LastError on failure.
  bool Connect()
  {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* addresses = nullptr;
    const std::string port = std::to_string(this->Options.Port);
    const int lookup = ::getaddrinfo(this->Options.Host.c_str(), port.c_str(), &hints, &addresses);
    if (lookup != 0)
    {
      this->SetError("cannot resolve host '" + this->Options.Host + "': " + ::gai_strerror(lookup));
      return false;
    }
    std::string error = "no address for host '" + this->Options.Host + "'";
    for (addrinfo* address = addresses; address && !this->StopRequested; address = address->ai_next)
    {
      const int fd = ::socket(address->ai_family, address->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, address->ai_protocol);
      if (fd < 0)
      {
        error = std::string("socket() failed: ") + std::strerror(errno);
        continue;
      }
      int result = ::connect(fd, address->ai_addr, address->ai_addrlen);
      if (result != 0 && errno == EINPROGRESS)
      {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(this->Options.ConnectTimeout);
        result = -1;
        errno = ETIMEDOUT;
        while (!this->StopRequested && std::chrono::steady_clock::now() < deadline)
        {
          pollfd descriptor{ fd, POLLOUT, 0 };
          const int ready = ::poll(&descriptor, 1, PollMilliseconds);
          if (ready > 0)
          {
            int socketError = 0;
            socklen_t length = sizeof(socketError);
            ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &socketError, &length);
            result = socketError == 0 ? 0 : -1;
            errno = socketError;
            break;
          }
        }
      }
      if (result == 0)
      {
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
        this->Socket = fd;
        ::freeaddrinfo(addresses);
        return true;
      }
      error = "cannot connect to " + this->Options.Host + ":" + port + ": " + std::strerror(errno);
      ::close(fd);
    }
    ::freeaddrinfo(addresses);
    this->SetError(error);
    return false;
  }

  /// Reads exactly `size` bytes (into `data`, or discarded when null).
  ReadResult ReadExactly(unsigned char* data, std::size_t size)
  {
    unsigned char scratch[4096];
    std::size_t done = 0;
    while (done < size)
    {
      if (this->StopRequested)
      {
        return ReadResult::Stopped;
      }
      pollfd descriptor{ this->Socket, POLLIN, 0 };
      const int ready = ::poll(&descriptor, 1, PollMilliseconds);
      if (ready < 0 && errno != EINTR)
      {
        this->SetError(std::string("poll() failed: ") + std::strerror(errno));
        return ReadResult::Error;
      }
      if (ready <= 0)
      {
        continue;
      }
      const std::size_t want = data ? size - done : std::min(size - done, sizeof(scratch));
      const ssize_t got = ::recv(this->Socket, data ? data + done : scratch, want, 0);
      if (got == 0)
      {
        this->SetError("the server closed the connection");
        return ReadResult::Closed;
      }
      if (got < 0)
      {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
        {
          continue;
        }
        this->SetError(std::string("receive failed: ") + std::strerror(errno));
        return ReadResult::Error;
      }
      done += static_cast<std::size_t>(got);
    }
    return ReadResult::Ok;
  }

  void Publish(ReceivedMessage message)
  {
    const double latency = message.SenderTimestamp > 0.0 ? message.ReceiveTime - message.SenderTimestamp : NAN;
    std::lock_guard<std::mutex> lock(this->Mutex);
    for (const ToolPose& pose : message.Poses)
    {
      this->Latest[pose.Name] = pose;
    }
    if (std::isfinite(latency))
    {
      this->Latencies.push_back(latency);
      if (this->Latencies.size() > this->Options.LatencySampleCapacity)
      {
        this->Latencies.pop_front();
      }
      this->LatencySum += latency;
      ++this->Stats.LatencyCount;
      this->Stats.LatencyMean = this->LatencySum / static_cast<double>(this->Stats.LatencyCount);
      this->Stats.LatencyMaximum = std::max(this->Stats.LatencyMaximum, latency);
    }
    this->Queue.push_back(std::move(message));
    while (this->Queue.size() > this->Options.MessageQueueCapacity)
    {
      this->Queue.pop_front();
      ++this->Stats.QueueDropped;
    }
  }

  /// Decodes one message whose CRC was checked; false (and LastError) when
  /// its body does not have the layout its type requires.
  bool Decode(const std::string& type, const std::string& device, const igtl_header& raw,
    const unsigned char* content, std::uint64_t contentSize, const std::map<std::string, std::string>& metadata,
    double receiveTime)
  {
    ReceivedMessage message;
    message.Type = type;
    message.DeviceName = device;
    message.ReceiveTime = receiveTime;
    {
      igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
      stamp->SetTime(static_cast<igtlUint64>(raw.timestamp));
      message.SenderTimestamp = raw.timestamp == 0 ? 0.0 : stamp->GetTimeStamp();
    }
    const double poseTime = message.SenderTimestamp > 0.0 ? message.SenderTimestamp : receiveTime;

    // The library's classes unpack a version-1 header followed by the body.
    igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
    header->InitPack();
    {
      igtl_header v1 = raw;
      v1.version = 1;
      v1.body_size = contentSize;
      v1.crc = 0;
      igtl_header_convert_byte_order(&v1);
      std::memcpy(header->GetPackPointer(), &v1, IGTL_HEADER_SIZE);
      header->Unpack();
    }
    auto unpack = [&](igtl::MessageBase* body) {
      body->SetMessageHeader(header);
      body->AllocatePack();
      if (contentSize > 0)
      {
        std::memcpy(body->GetPackBodyPointer(), content, static_cast<std::size_t>(contentSize));
      }
      return (body->Unpack(0) & igtl::MessageHeader::UNPACK_BODY) != 0;
    };
    const auto status = metadata.find("TransformStatus");
    const bool valid = status == metadata.end() || status->second == "OK";

    if (type == "TRANSFORM")
    {
      if (contentSize != IGTL_TRANSFORM_SIZE)
      {
        this->SetError("TRANSFORM " + device + " has a body of " + std::to_string(contentSize) + " bytes, expected 48");
        return false;
      }
      igtl::TransformMessage::Pointer transform = igtl::TransformMessage::New();
      if (!unpack(transform))
      {
        this->SetError("cannot unpack TRANSFORM " + device);
        return false;
      }
      igtl::Matrix4x4 m;
      transform->GetMatrix(m);
      ToolPose pose;
      pose.Name = TransformName(device);
      pose.Matrix = FromIgtl(m);
      pose.Timestamp = poseTime;
      pose.Valid = valid && AllFinite(pose.Matrix);
      message.Poses.push_back(pose);
      this->Count([](OpenIGTLinkStatistics& s) { ++s.Transforms; });
    }
    else if (type == "POSITION")
    {
      if (contentSize != 12 && contentSize != 24 && contentSize != 28)
      {
        this->SetError("POSITION " + device + " has a body of " + std::to_string(contentSize) + " bytes, expected 12, 24 or 28");
        return false;
      }
      igtl::PositionMessage::Pointer position = igtl::PositionMessage::New();
      position->SetPackTypeByBodySize(static_cast<int>(contentSize));
      if (!unpack(position))
      {
        this->SetError("cannot unpack POSITION " + device);
        return false;
      }
      float p[3] = { 0, 0, 0 };
      float q[4] = { 0, 0, 0, 1 };
      position->GetPosition(p);
      if (contentSize > 12)
      {
        position->GetQuaternion(q);
      }
      ToolPose pose;
      pose.Name = TransformName(device);
      // OpenIGTLink quaternions are (x, y, z, w).
      Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
      const double norm = rotation.norm();
      pose.Valid = valid && std::isfinite(norm) && norm > 0.5 && std::isfinite(p[0] + p[1] + p[2]);
      if (pose.Valid)
      {
        pose.Matrix.topLeftCorner<3, 3>() = rotation.normalized().toRotationMatrix();
      }
      pose.Matrix.topRightCorner<3, 1>() = Eigen::Vector3d(p[0], p[1], p[2]);
      pose.Timestamp = poseTime;
      message.Poses.push_back(pose);
      this->Count([](OpenIGTLinkStatistics& s) { ++s.Positions; });
    }
    else if (type == "TDATA")
    {
      if (contentSize % IGTL_TDATA_ELEMENT_SIZE != 0)
      {
        this->SetError("TDATA " + device + " has a body of " + std::to_string(contentSize) +
          " bytes, not a multiple of the 70-byte element");
        return false;
      }
      igtl::TrackingDataMessage::Pointer data = igtl::TrackingDataMessage::New();
      if (!unpack(data))
      {
        this->SetError("cannot unpack TDATA " + device);
        return false;
      }
      for (int i = 0; i < data->GetNumberOfTrackingDataElements(); ++i)
      {
        igtl::TrackingDataElement::Pointer element;
        data->GetTrackingDataElement(i, element);
        igtl::Matrix4x4 m;
        element->GetMatrix(m);
        std::string name;
        if (!FixedString(element->GetName(), std::strlen(element->GetName()), name) || name.empty())
        {
          this->SetError("TDATA " + device + " element " + std::to_string(i) + " has an unprintable or empty name");
          return false;
        }
        ToolPose pose;
        pose.Name = TransformName(name);
        pose.Matrix = FromIgtl(m);
        pose.Timestamp = poseTime;
        pose.Valid = valid && AllFinite(pose.Matrix);
        message.Poses.push_back(pose);
      }
      this->Count([](OpenIGTLinkStatistics& s) { ++s.TrackingData; });
    }
    else if (type == "STRING")
    {
      if (contentSize < 4 || BigEndian16(content + 2) + 4u != contentSize)
      {
        this->SetError("STRING " + device + " has a length field that does not match its body of " +
          std::to_string(contentSize) + " bytes");
        return false;
      }
      igtl::StringMessage::Pointer text = igtl::StringMessage::New();
      if (!unpack(text))
      {
        this->SetError("cannot unpack STRING " + device);
        return false;
      }
      message.Text = text->GetString();
      this->Count([](OpenIGTLinkStatistics& s) { ++s.Strings; });
    }
    this->Publish(std::move(message));
    return true;
  }

  /// Splits a version-2 body into content and metadata (protocol v3:
  /// extended header, content, metadata header, metadata).
  bool SplitVersion2(const std::string& type, const std::vector<unsigned char>& body, std::uint64_t& offset,
    std::uint64_t& size, std::map<std::string, std::string>& metadata)
  {
    if (body.size() < 12)
    {
      this->SetError(type + " version-2 body shorter than its 12-byte extended header");
      return false;
    }
    const std::uint64_t extended = BigEndian16(body.data());
    const std::uint64_t metaHeader = BigEndian16(body.data() + 2);
    const std::uint64_t metaSize = BigEndian32(body.data() + 4);
    if (extended < 12 || extended + metaHeader + metaSize > body.size())
    {
      this->SetError(type + " version-2 extended header does not fit its body");
      return false;
    }
    offset = extended;
    size = body.size() - extended - metaHeader - metaSize;
    const unsigned char* p = body.data() + extended + size;
    if (metaHeader >= 2)
    {
      const std::uint64_t count = BigEndian16(p);
      if (2 + 8 * count > metaHeader)
      {
        this->SetError(type + " metadata header is shorter than its entry count");
        return false;
      }
      const unsigned char* values = p + metaHeader;
      std::uint64_t used = 0;
      for (std::uint64_t i = 0; i < count; ++i)
      {
        const unsigned char* entry = p + 2 + 8 * i;
        const std::uint64_t keySize = BigEndian16(entry);
        const std::uint64_t valueSize = BigEndian32(entry + 4);
        if (used + keySize + valueSize > metaSize)
        {
          this->SetError(type + " metadata entries overrun the metadata");
          return false;
        }
        metadata[std::string(reinterpret_cast<const char*>(values + used), keySize)] =
          std::string(reinterpret_cast<const char*>(values + used + keySize), valueSize);
        used += keySize + valueSize;
      }
    }
    return true;
  }

  /// Receives until the connection ends; returns when it does or on Stop().
  void Receive()
  {
    std::vector<unsigned char> body;
    while (!this->StopRequested)
    {
      unsigned char headerBytes[IGTL_HEADER_SIZE];
      if (this->ReadExactly(headerBytes, IGTL_HEADER_SIZE) != ReadResult::Ok)
      {
        return;
      }
      const double receiveTime = SystemTimeNow();
      igtl_header raw;
      std::memcpy(&raw, headerBytes, IGTL_HEADER_SIZE);
      igtl_header_convert_byte_order(&raw);
      this->Count([](OpenIGTLinkStatistics& s) { ++s.Messages; });

      std::string type;
      std::string device;
      if (raw.version < 1 || raw.version > 3 || !FixedString(raw.name, IGTL_HEADER_TYPE_SIZE, type) || type.empty() ||
        !FixedString(raw.device_name, IGTL_HEADER_NAME_SIZE, device))
      {
        // Nothing after a garbled header can be trusted to start a message.
        this->Count([](OpenIGTLinkStatistics& s) { ++s.MalformedMessages; });
        this->SetError("malformed OpenIGTLink header (version " + std::to_string(raw.version) +
          ", unprintable type or device name): connection dropped");
        return;
      }
      if (raw.body_size > this->Options.MaximumBodySize)
      {
        this->Count([](OpenIGTLinkStatistics& s) { ++s.OversizedBodies; });
        this->SetError(type + " " + device + " declares a body of " + std::to_string(raw.body_size) +
          " bytes, above the limit of " + std::to_string(this->Options.MaximumBodySize) + ": connection dropped");
        return;
      }
      const bool known = type == "TRANSFORM" || type == "POSITION" || type == "TDATA" || type == "STRING";
      if (!known)
      {
        if (this->ReadExactly(nullptr, static_cast<std::size_t>(raw.body_size)) != ReadResult::Ok)
        {
          return;
        }
        this->Count([](OpenIGTLinkStatistics& s) { ++s.SkippedUnknown; });
        continue;
      }
      body.resize(static_cast<std::size_t>(raw.body_size));
      if (!body.empty() && this->ReadExactly(body.data(), body.size()) != ReadResult::Ok)
      {
        return;
      }
      const igtl_uint64 crc = crc64(body.data(), body.size(), 0ULL);
      if (crc != raw.crc)
      {
        this->Count([](OpenIGTLinkStatistics& s) { ++s.CrcErrors; });
        this->SetError("CRC mismatch in " + type + " " + device + ": message dropped");
        continue;
      }
      std::uint64_t offset = 0;
      std::uint64_t size = body.size();
      std::map<std::string, std::string> metadata;
      bool decoded = raw.version < 2 || this->SplitVersion2(type, body, offset, size, metadata);
      decoded = decoded && this->Decode(type, device, raw, body.data() + offset, size, metadata, receiveTime);
      if (!decoded)
      {
        this->Count([](OpenIGTLinkStatistics& s) { ++s.MalformedMessages; });
      }
    }
  }

  void Run()
  {
    double delay = this->Options.ReconnectInitialDelay;
    while (!this->StopRequested)
    {
      this->SetState(ConnectionState::Connecting);
      if (this->Connect())
      {
        {
          std::lock_guard<std::mutex> lock(this->Mutex);
          this->State = ConnectionState::Connected;
          ++this->Stats.Connections;
        }
        delay = this->Options.ReconnectInitialDelay;
        this->Receive();
        this->CloseSocket();
        if (this->StopRequested)
        {
          break;
        }
        this->Count([](OpenIGTLinkStatistics& s) { ++s.Disconnections; });
      }
      if (!this->Options.Reconnect)
      {
        this->SetState(ConnectionState::Failed);
        return;
      }
      this->SetState(ConnectionState::WaitingToReconnect);
      if (!this->Wait(delay))
      {
        break;
      }
      delay = std::min(delay * 2.0, this->Options.ReconnectMaximumDelay);
    }
    this->CloseSocket();
    this->SetState(ConnectionState::Stopped);
  }
};

OpenIGTLinkClient::OpenIGTLinkClient(OpenIGTLinkClientOptions options)
  : Impl(std::make_unique<Internals>())
{
  if (options.Host.empty())
  {
    throw std::invalid_argument("OpenIGTLink client: the host name is empty");
  }
  if (options.Port < 1 || options.Port > 65535)
  {
    throw std::invalid_argument("OpenIGTLink client: port " + std::to_string(options.Port) + " is outside 1-65535");
  }
  if (!(options.ConnectTimeout > 0) || !(options.ReconnectInitialDelay > 0) ||
    !(options.ReconnectMaximumDelay >= options.ReconnectInitialDelay))
  {
    throw std::invalid_argument("OpenIGTLink client: time-outs and delays must be positive (maximum >= initial delay)");
  }
  if (options.MaximumBodySize > (1u << 30))
  {
    throw std::invalid_argument("OpenIGTLink client: a body limit of " + std::to_string(options.MaximumBodySize) +
      " bytes is above 1 GiB");
  }
  if (options.MessageQueueCapacity == 0)
  {
    options.MessageQueueCapacity = 1;
  }
  this->Impl->Options = std::move(options);
}

OpenIGTLinkClient::~OpenIGTLinkClient()
{
  this->Stop();
}

void OpenIGTLinkClient::Start()
{
  if (this->Impl->Thread.joinable())
  {
    const ConnectionState state = this->State();
    if (state != ConnectionState::Failed && state != ConnectionState::Stopped)
    {
      return; // already running
    }
    this->Impl->Thread.join(); // a run that gave up (Reconnect = false): start afresh
  }
  this->Impl->StopRequested = false;
  this->Impl->SetState(ConnectionState::Connecting);
  this->Impl->Thread = std::thread([this] { this->Impl->Run(); });
}

void OpenIGTLinkClient::Stop()
{
  {
    std::lock_guard<std::mutex> lock(this->Impl->Mutex);
    this->Impl->StopRequested = true;
  }
  this->Impl->StopSignal.notify_all();
  if (this->Impl->Thread.joinable())
  {
    this->Impl->Thread.join();
  }
  this->Impl->SetState(ConnectionState::Stopped);
}

std::string OpenIGTLinkClient::Description() const
{
  return "OpenIGTLink " + this->Impl->Options.Host + ":" + std::to_string(this->Impl->Options.Port);
}

std::optional<ToolPose> OpenIGTLinkClient::LatestPose(const std::string& transformName) const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  const auto found = this->Impl->Latest.find(TransformName(transformName));
  if (found == this->Impl->Latest.end())
  {
    return std::nullopt;
  }
  return found->second;
}

std::vector<std::string> OpenIGTLinkClient::TransformNames() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  std::vector<std::string> names;
  for (const auto& entry : this->Impl->Latest)
  {
    names.push_back(entry.first);
  }
  return names;
}

bool OpenIGTLinkClient::IsConnected() const
{
  return this->State() == ConnectionState::Connected;
}

ConnectionState OpenIGTLinkClient::State() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  return this->Impl->State;
}

std::string OpenIGTLinkClient::LastError() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  return this->Impl->LastError;
}

OpenIGTLinkStatistics OpenIGTLinkClient::Statistics() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  return this->Impl->Stats;
}

std::vector<double> OpenIGTLinkClient::LatencySamples() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  return std::vector<double>(this->Impl->Latencies.begin(), this->Impl->Latencies.end());
}

std::vector<ReceivedMessage> OpenIGTLinkClient::TakeMessages()
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  std::vector<ReceivedMessage> messages(
    std::make_move_iterator(this->Impl->Queue.begin()), std::make_move_iterator(this->Impl->Queue.end()));
  this->Impl->Queue.clear();
  return messages;
}

std::vector<ReceivedMessage> OpenIGTLinkClient::TakeStrings()
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  std::vector<ReceivedMessage> strings;
  std::deque<ReceivedMessage> rest;
  for (auto& message : this->Impl->Queue)
  {
    (message.Type == "STRING" ? strings.emplace_back(std::move(message)) : rest.emplace_back(std::move(message)));
  }
  this->Impl->Queue.swap(rest);
  return strings;
}
} // namespace tracking
} // namespace lapnav
